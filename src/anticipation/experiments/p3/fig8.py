"""P3 Fig. 8: switching from tracking to evasion and back (P3 §III-B.5).

Paper: "At the beginning of the interaction, there is a certain amount of visual error and
``a_s = -1``. The robot compensates for this error by saccading to the object. At timestep 34,
parameter ``a_s = 1``, changing the robot's behaviour from tracking to evasive movements. This
is indicated by the increasing visual error. At timestep 47, parameter ``a_s = -1`` [...] the
visual error decreases." Here: the same schedule, with a hand-held cup that starts off-centre
and drifts slowly. The visual error is evaluated with the cup's true projection (ground truth,
for evaluation), because under evasion the cup may leave the image. Targets (issues 6 and 14),
in every trial: evasion raises the error (the largest error in steps 34–47 exceeds the error at
step 34 by at least 0.05, 5 % of the image), and tracking brings it down again (the error at the
last step, 79, lies at least 0.05 below that largest error).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from anticipation._seeding import resolve_rng
from anticipation.experiments.base import (
    Experiment,
    ExperimentResult,
    Figure,
    RunContext,
    Target,
    register,
)
from anticipation.experiments.p3 import _pipeline as P

ID = "p3.fig8"
RISE = 0.05
"""Rise (and fall) of the true visual error the targets require (5 % of the image)."""


@dataclasses.dataclass(frozen=True)
class Fig8Config(P.P3Config):
    """Fig. 8's config: P3's shared sizes; ``switch_trials`` trials are run.

    The schedule is P3's (:data:`~anticipation.experiments.p3._scenarios.SWITCH_STEPS`).
    """


def measure(ctx: RunContext, cfg: Fig8Config) -> dict[str, Any]:
    """The trials and their true visual errors at the switches, the peak and the end."""
    m = P.models(ctx, cfg)
    seeds = [int(s) for s in resolve_rng(ctx.seed + 8).integers(0, 2**31, size=cfg.switch_trials)]
    trials = ctx.map(P.switch_trial, [(m.directory, s) for s in seeds])
    return {
        "e_true_first": [np.asarray(tr["e_true"]) for tr in trials[:3]],
        **{
            k: np.array([tr[k] for tr in trials]) for k in ("e_switch", "e_peak", "e_back", "e_end")
        },
    }


def figures(ctx: RunContext, cfg: Fig8Config, measured: dict[str, Any]) -> list[Figure]:
    """The true visual error of up to three trials, the evasion phase shaded."""
    on, off, _ = P.SWITCH_STEPS
    plt = P.pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for k, e in enumerate(measured["e_true_first"]):
        ax.plot(np.arange(len(e)), e, lw=1.2, label=f"trial {k + 1}")
    ax.axvspan(on, off, color="orange", alpha=0.2, label="$a_s = +1$ (evasion)")
    ax.set_xlabel("time step (1/7 s)")
    ax.set_ylabel("visual error (true cup projection)")
    ax.set_title(f"P3 Fig. 8: switching tracking / evasion ({cfg.scale})")
    ax.legend(fontsize=7)
    fig.tight_layout()
    rel = ctx.save_figure(fig, "p3_fig8.png", dpi=110)
    return [
        Figure(
            rel,
            "Paper: the error rises once a_s switches to +1 at step 34 and falls after it "
            "returns to -1 at step 47. This run: the true visual error of up to three "
            "trials, the evasion phase shaded.",
        )
    ]


def result(cfg: Fig8Config, measured: dict[str, Any], figures: list[Figure]) -> ExperimentResult:
    """The rise and the fall targets, and the result."""
    e_switch, e_peak = measured["e_switch"], measured["e_peak"]
    e_back, e_end = measured["e_back"], measured["e_end"]
    n = len(e_switch)
    rises = e_peak >= e_switch + RISE
    falls = e_end <= e_peak - RISE
    on, off, n_steps = P.SWITCH_STEPS
    last = n_steps - 1
    targets = [
        Target(
            f"evasion raises the visual error (peak in steps {on}-{off} >= error at {on} + "
            f"{RISE}) in every trial",
            {"rises": int(rises.sum()), "trials": n},
            bool(rises.all()),
            paper="error increases after step 34",
        ),
        Target(
            f"tracking brings it down again (error at the last step, {last}, <= peak in steps "
            f"{on}-{off} - {RISE}) in every trial",
            {"falls": int(falls.sum()), "trials": n},
            bool(falls.all()),
            paper="error decreases after step 47",
        ),
    ]
    return ExperimentResult(
        id=ID,
        title="P3 Fig. 8: switching between tracking and evasion",
        values={
            "e_at_switch": e_switch.tolist(),
            "e_peak_evasion": e_peak.tolist(),
            "e_at_switch_back": e_back.tolist(),
            "e_end": e_end.tolist(),
            "rises": f"{int(rises.sum())} of {n}",
            "falls_again": f"{int(falls.sum())} of {n}",
        },
        paper={"switch_steps": [on, off]},
        targets=targets,
        figures=figures,
        notes=P.scale_note(cfg)
        + " Under evasion the cup often leaves the image; the selector then uses the feature "
        "predictor's output, which brings the head back once tracking resumes.",
    )


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring): measure, draw, judge."""
    cfg = Fig8Config.for_scale(ctx.scale)
    measured = measure(ctx, cfg)
    return result(cfg, measured, figures(ctx, cfg, measured))


EXPERIMENT = register(
    Experiment(id=ID, paper="p3", title="P3 Fig. 8: behaviour switching", run=run, stages=P.stages)
)
