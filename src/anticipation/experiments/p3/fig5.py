"""P3 Fig. 5: complex head motion composed of five basic actions (P3 §III-B.2).

Paper: "Our system generates that sequences by continuously selecting and switching between the
taught simple sequences (basic actions), represented by the context indexes 0 to 4" (idle,
left, right, down, up), e.g. ``c_opt = 3`` (down) raising the pitch, ``c_opt = 2`` (right)
correcting the yaw, ``c_opt = 0`` (idle) holding both. Here: the selected context per time step
of the Fig. 4 interaction (trial 1) beside the joint trajectories it produced. The values check
that each basic action moves the joints the way it was taught (the mean joint change per cycle
for each selected context).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from anticipation.experiments.base import Experiment, ExperimentResult, Figure, RunContext, register
from anticipation.experiments.p3 import _pipeline as P
from anticipation.explore.head_recording import BASIC_ACTIONS

ID = "p3.fig5"


@dataclasses.dataclass(frozen=True)
class Fig5Config(P.P3Config):
    """P3's shared sizes; Fig. 5 reads the Fig. 4 trials (``p3-tracking``) and runs nothing."""


def measure(ctx: RunContext, cfg: Fig5Config) -> dict[str, Any]:
    """Selected contexts per cycle, their counts and the joint change each one produced."""
    runs = P.tracking_runs(ctx, cfg)
    r0 = runs[0]
    c = r0["c_opt"].astype(int)
    all_c = np.concatenate([r["c_opt"] for r in runs]).astype(int)
    dj = np.concatenate([np.diff(r["joints"], axis=0) for r in runs])
    cc = np.concatenate([r["c_opt"][:-1] for r in runs]).astype(int)
    effect = {
        BASIC_ACTIONS[k]: (dj[cc == k].mean(0).tolist() if np.any(cc == k) else None)
        for k in range(5)
    }
    return {
        "c_trial1": c,
        "joints_trial1": r0["joints"],
        "counts": {BASIC_ACTIONS[k]: int(np.sum(all_c == k)) for k in range(5)},
        "switches": int(np.sum(np.diff(c) != 0)),
        "effect": effect,
    }


def figures(ctx: RunContext, cfg: Fig5Config, measured: dict[str, Any]) -> list[Figure]:
    """Trial 1's selected context above its joint trajectories."""
    c, joints = measured["c_trial1"], measured["joints_trial1"]
    t = np.arange(len(c))
    plt = P.pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(7, 4.8), sharex=True)
    axes[0].step(t, c, where="post", color="k", lw=1)
    axes[0].set_yticks(range(5), [f"{k} {n}" for k, n in enumerate(BASIC_ACTIONS)])
    axes[0].set_ylabel("selected context $c_{opt}$")
    axes[0].set_title(f"P3 Fig. 5: action selection while tracking (trial 1, {cfg.scale})")
    axes[1].plot(t, joints[:, 0], label="yaw")
    axes[1].plot(t, joints[:, 1], label="pitch (+ = down)")
    axes[1].set_xlabel("time step (1/7 s)")
    axes[1].set_ylabel("joint position (normalised)")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    rel = ctx.save_figure(fig, "p3_fig5.png", dpi=110)
    return [
        Figure(
            rel,
            "Paper: the head motion of Fig. 4 emerges from switching between the five "
            "taught contexts (e.g. down, then a right correction, then idle). This run: "
            "the selected context and the joint trajectories of trial 1 of Fig. 4.",
        )
    ]


def result(cfg: Fig5Config, measured: dict[str, Any], figures: list[Figure]) -> ExperimentResult:
    """The result (no target: P3 shows the figure)."""
    return ExperimentResult(
        id=ID,
        title="P3 Fig. 5: selected basic action per time step",
        values={
            "counts_per_context": measured["counts"],
            "switches_trial1": measured["switches"],
            "n_steps_trial1": int(len(measured["c_trial1"])),
            "mean_joint_change_per_cycle": measured["effect"],
        },
        paper={"contexts": "0 idle, 1 left, 2 right, 3 down, 4 up"},
        figures=figures,
        notes=P.scale_note(cfg)
        + " 'mean_joint_change_per_cycle' is the mean change (yaw, pitch) of the joint readings "
        "in the cycle after each context was selected: left raises yaw, down raises pitch.",
    )


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring): measure, draw, report."""
    cfg = Fig5Config.for_scale(ctx.scale)
    measured = measure(ctx, cfg)
    return result(cfg, measured, figures(ctx, cfg, measured))


EXPERIMENT = register(
    Experiment(
        id=ID,
        paper="p3",
        title="P3 Fig. 5: composing motion from primitives",
        run=run,
        stages=P.stages,
    )
)
