"""P1 Figs. 12-13: dead end or passage by simulated obstacle avoidance (P1 §4.2).

From the camera image of each of the 16 setups of Fig. 11 (``world/scenes/p1-deadend``), every
training-run combination simulates the obstacle-avoidance rules of §4.2
(:class:`~anticipation.simulate.plans.AvoidancePlan`) until the mental image shows a blocked
front (dead end) or free space (passage). Measured: the classification of every setup in every
run, the prediction steps for all 16 setups together (P1: 265 on average over six runs, min 228,
max 293), the final mental images of one run (Fig. 13) and one simulation as an animation
(Fig. 12, setup 16). The scenes' labels score the verdicts; the simulation never sees them.

Target (issue 14): all 16 setups classified correctly in at least 5 of 6 training runs. A scale
with n runs needs ``ceil(5 n / 6)`` of them (:func:`runs_needed`: 5 of 6 at paper scale, 2 of 2
at quick scale, 1 of 1 at tiny scale). P1 reached 4 of 6, reported beside it.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from anticipation.experiments.base import (
    Experiment,
    ExperimentResult,
    Figure,
    RunContext,
    Target,
    register,
)
from anticipation.experiments.p1 import _judgments as J
from anticipation.experiments.p1 import _stages as S
from anticipation.experiments.p1._config import P1Config
from anticipation.experiments.p1._deadends import AVOIDANCE_STEP_CAP, score
from anticipation.simulate.plans import AvoidancePlan

ID = "p1.fig13"
PAPER_STEPS = {"mean": 265, "min": 228, "max": 293}
RUNS_ALL_RIGHT = (5, 6)
"""Issue 14: all 16 setups right in at least 5 of 6 training runs."""


@dataclasses.dataclass(frozen=True)
class Fig13Config(P1Config):
    """Sizes and protocol of P1 Figs. 12-13.

    Attributes:
        step_cap: steps per simulation at most (``AvoidancePlan.max_steps``,
            :data:`~anticipation.experiments.p1._deadends.AVOIDANCE_STEP_CAP`).
        runs_all_right: ``(k, of)``: all setups right in at least k of ``of`` runs, scaled.
        animated_setup: the setup (1-based) shown as Fig. 12's animation.
    """

    step_cap: int = AVOIDANCE_STEP_CAP["quick"]
    runs_all_right: tuple[int, int] = RUNS_ALL_RIGHT
    animated_setup: int = 16

    PER_SCALE = {scale: {"step_cap": cap} for scale, cap in AVOIDANCE_STEP_CAP.items()}


def runs_needed(n_runs: int, k_of: tuple[int, int] = RUNS_ALL_RIGHT) -> int:
    """Runs of ``n_runs`` that must classify all 16 setups: 5 of 6 scaled, ``ceil(5 n / 6)``.

    Example:
        >>> [runs_needed(n) for n in (1, 2, 3, 6, 12)]
        [1, 2, 3, 5, 10]
    """
    k, of = k_of
    return -(-k * n_runs // of)


def indistinguishable_pairs(
    images: np.ndarray, labels: list[str | None], threshold: float = 0.5
) -> list[list[int]]:
    """Pairs of setups (1-based) of different labels whose start images look the same.

    Two start images "look the same" when no pixel differs by ``threshold`` or more; then no
    judgment from the single image can separate them. An evaluation diagnostic of the scene
    set (it uses the labels), never part of a judgment.
    """
    out = []
    for i in range(len(images)):
        for j in range(i + 1, len(images)):
            if labels[i] != labels[j] and np.abs(images[i] - images[j]).max() < threshold:
                out.append([i + 1, j + 1])
    return out


def measure(ctx: RunContext, cfg: Fig13Config) -> dict[str, Any]:
    """Simulate the avoidance on the 16 setups for every training run and score the verdicts.

    Returns:
        ``scenes``, ``runs``, ``outs`` (per run: verdicts, steps, images, sectors, commands),
        ``steps`` (runs, setups), ``errors`` (:func:`score` per run), ``n_wrong`` per run;
        ``forward_alone`` and ``novelty_gate``: the same avoidance with each forward model
        alone and with the novelty-gated denoiser (``J.side_judgments``).
    """
    scenes = J.observe_group(ctx, "p1-deadend")
    runs = J.training_runs(ctx)
    plan = AvoidancePlan(max_steps=cfg.step_cap)
    outs = J.map_plan(ctx, plan, runs, scenes, keep=True, desc=f"{ID} avoidance")
    errors = [score(o["verdicts"], scenes.labels) for o in outs]
    return {
        **J.side_judgments(ctx, plan, scenes, ID, runs),  # beside P1's runs: alone, gated
        "scenes": scenes,
        "runs": runs,
        "outs": outs,
        "steps": np.array([o["steps"] for o in outs], dtype=np.int64),  # (runs, setups)
        "errors": errors,
        "n_wrong": np.array([len(e["dead_end"]) + len(e["passage"]) for e in errors]),
    }


def figures(ctx: RunContext, cfg: Fig13Config, measured: dict[str, Any]) -> list[Figure]:
    """Fig. 13's final mental images and Fig. 12's animation, of the best training run."""
    from anticipation.experiments.p1._deadend_figures import avoidance_figures

    best = int(np.argmin(measured["n_wrong"]))
    run, out = measured["runs"][best], measured["outs"][best]
    return avoidance_figures(ctx, measured["scenes"], run, out, cfg.animated_setup)


def result(cfg: Fig13Config, measured: dict[str, Any], figures: list[Figure]) -> ExperimentResult:
    """The target of the module docstring and the result."""
    scenes, runs, outs = measured["scenes"], measured["runs"], measured["outs"]
    steps, errors, n_wrong = measured["steps"], measured["errors"], measured["n_wrong"]
    verdicts = [o["verdicts"] for o in outs]
    totals = steps.sum(axis=1)
    n = len(runs)
    all_right = int(np.sum(n_wrong == 0))
    table = []
    for s, name in enumerate(scenes.names):
        row = {"setup": s + 1, "scene": name, "label": scenes.labels[s]}
        for r, tr in enumerate(runs):
            row[f"{tr.label} verdict"] = verdicts[r][s]
            row[f"{tr.label} steps"] = int(steps[r, s])
        for label, alone_verdicts in measured["forward_alone"]["verdicts"].items():
            row[f"{label} alone verdict"] = alone_verdicts[s]  # no denoiser, no target
        for label, gated_verdicts in measured["novelty_gate"]["verdicts"].items():
            row[f"{label} verdict"] = gated_verdicts[s]  # F1D1g: the novelty-gated denoiser
        table.append(row)

    twins = indistinguishable_pairs(scenes.images, scenes.labels)
    gate = measured["novelty_gate"]
    need = runs_needed(n, cfg.runs_all_right)
    k, of = cfg.runs_all_right
    targets = [
        Target(
            f"all 16 setups classified correctly in >= {need} of {n} training runs (issue 14: "
            f">= {k} of {of} runs, scaled to this scale's {n} as ceil({k} n / {of}))",
            measured={"runs all correct": all_right, "runs": n, "setups": len(scenes.names)},
            meets=all_right >= need and len(scenes.names) == 16,
            paper="4 of 6 runs",
            caveat=J.runs_caveat(runs),
        ),
        Target(
            f"the same with the novelty-gated denoiser (beyond P1): all 16 right in >= {need} "
            f"of {n} runs",
            measured={"runs all correct": gate["runs_all_correct"], "runs": n},
            meets=gate["runs_all_correct"] >= need and len(scenes.names) == 16,
            paper="4 of 6 runs",
            caveat=f"beyond P1: denoiser novelty gate at quantile {gate['novelty_quantile']}",
        ),
    ]
    values = {
        "runs": [tr.label for tr in runs],
        "setups": len(scenes.names),
        "runs_all_correct": all_right,
        "errors_per_run": n_wrong.tolist(),
        "misclassified": {tr.label: e for tr, e in zip(runs, errors, strict=True)},
        "steps_total": {
            "mean": float(totals.mean()),
            "min": int(totals.min()),
            "max": int(totals.max()),
            "per_run": totals.tolist(),
        },
        "steps_per_setup": J.min_mean_max(steps),
        "wall_s_per_run": [round(float(o["wall_s"]), 3) for o in outs],
        "indistinguishable_pairs": twins,
        "forward_alone": measured["forward_alone"],
        "novelty_gate": gate,
    }
    alone = measured["forward_alone"]
    notes = (
        f"{n} training-run combination(s) at scale {cfg.scale} "
        f"(P1: 6 = 2 forward x 3 mixture trainings). Prediction steps are totals over all "
        "16 setups, as in P1 (265 ≈ 30x fewer than the recursive search's 8001). An undecided "
        f"simulation (step cap {cfg.step_cap}) counts as an error. Beside the target, "
        "forward_alone: each forward model without denoiser, runs all correct "
        f"{alone['runs_all_correct']} of {len(alone['runs'])}; novelty_gate: P1's runs with the "
        f"denoiser's novelty gate, runs all correct {gate['runs_all_correct']} of {n}."
    )
    if twins:
        notes += (
            " The start images of setups "
            + ", ".join(f"{a} and {b}" for a, b in twins)
            + " (one a dead end, one a passage) differ by less than the obstacle threshold in "
            "every pixel: the difference lies beyond the retina's range, so no judgment from "
            "the single image can tell them apart and at most one of each pair is right."
        )
    return ExperimentResult(
        id=ID,
        title="P1 Figs. 12-13: dead end or passage by simulated obstacle avoidance",
        values=values,
        paper={"runs_all_correct": "4 of 6", "steps_total": PAPER_STEPS},
        targets=targets,
        figures=figures,
        tables={"classification per setup and training run": table},
        notes=notes,
    )


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring)."""
    cfg = Fig13Config.for_scale(ctx.scale)
    measured = measure(ctx, cfg)
    return result(cfg, measured, figures(ctx, cfg, measured))


EXPERIMENT = register(
    Experiment(
        id=ID,
        paper="p1",
        title="P1 Figs. 12-13: dead end or passage by simulated obstacle avoidance",
        run=run,
        stages=S.training_stages,
    )
)
