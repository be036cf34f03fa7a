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

import numpy as np

from anticipation.errors import ExperimentError
from anticipation.experiments.base import (
    Experiment,
    ExperimentResult,
    Figure,
    RunContext,
    Target,
    register,
)
from anticipation.experiments.p1 import _judgments as J
from anticipation.simulate.plans import AvoidancePlan

ID = "p1.fig13"
PAPER_STEPS = {"mean": 265, "min": 228, "max": 293}
ANIMATED_SETUP = 16
RUNS_ALL_RIGHT = (5, 6)
"""Issue 14: all 16 setups right in at least 5 of 6 training runs."""
STEP_CAP = {"tiny": 30, "quick": 200, "paper": 200}
"""Step cap per simulation (``AvoidancePlan.max_steps``); P1 needed about 17 steps per setup.
The tiny scale's untrained models rarely stop, so its cap only bounds the smoke test's time."""


def runs_needed(n_runs: int) -> int:
    """Runs of ``n_runs`` that must classify all 16 setups: 5 of 6 scaled, ``ceil(5 n / 6)``.

    Example:
        >>> [runs_needed(n) for n in (1, 2, 3, 6, 12)]
        [1, 2, 3, 5, 10]
    """
    k, of = RUNS_ALL_RIGHT
    return -(-k * n_runs // of)


def score(verdicts: list[str | None], labels: list[str | None]) -> dict[str, list[int]]:
    """Misclassified setups (1-based numbers) by true class; an undecided verdict is an error."""
    out: dict[str, list[int]] = {"dead_end": [], "passage": [], "undecided": []}
    for k, (v, lab) in enumerate(zip(verdicts, labels, strict=True)):
        if lab not in ("dead_end", "passage"):
            raise ExperimentError(
                f"{ID}: setup {k + 1} has label {lab!r}; allowed: 'dead_end' or 'passage' "
                "(the scene files of world/scenes/p1-deadend)."
            )
        if v is None:
            out["undecided"].append(k + 1)
        if v != lab:
            out[lab].append(k + 1)
    return out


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


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring)."""
    scenes = J.observe_group(ctx, "p1-deadend")
    runs = J.training_runs(ctx)
    plan = AvoidancePlan(max_steps=STEP_CAP[ctx.scale])
    n = len(runs)
    outs = J.map_plan(ctx, plan, runs, scenes, keep=True, desc=f"{ID} avoidance")
    verdicts = [o["verdicts"] for o in outs]
    steps = np.array([o["steps"] for o in outs], dtype=np.int64)  # (runs, setups)
    totals = steps.sum(axis=1)
    errors = [score(v, scenes.labels) for v in verdicts]
    n_wrong = np.array([len(e["dead_end"]) + len(e["passage"]) for e in errors])
    all_right = int(np.sum(n_wrong == 0))

    best = int(np.argmin(n_wrong))
    figures = _figures(ctx, scenes, runs[best], outs[best], scenes.labels)

    table = []
    for s, name in enumerate(scenes.names):
        row = {"setup": s + 1, "scene": name, "label": scenes.labels[s]}
        for r, tr in enumerate(runs):
            row[f"{tr.label} verdict"] = verdicts[r][s]
            row[f"{tr.label} steps"] = int(steps[r, s])
        table.append(row)

    twins = indistinguishable_pairs(scenes.images, scenes.labels)
    need = runs_needed(n)
    targets = [
        Target(
            f"all 16 setups classified correctly in >= {need} of {n} training runs (issue 14: "
            f">= {RUNS_ALL_RIGHT[0]} of {RUNS_ALL_RIGHT[1]} runs, scaled to this scale's {n} "
            f"as ceil({RUNS_ALL_RIGHT[0]} n / {RUNS_ALL_RIGHT[1]}))",
            measured={"runs all correct": all_right, "runs": n, "setups": len(scenes.names)},
            meets=all_right >= need and len(scenes.names) == 16,
            paper="4 of 6 runs",
            caveat=J.runs_caveat(runs),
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
    }
    notes = (
        f"{n} training-run combination(s) at scale {ctx.scale} "
        f"(P1: 6 = 2 forward x 3 mixture trainings). Prediction steps are totals over all "
        "16 setups, as in P1 (265 ≈ 30x fewer than the recursive search's 8001). An undecided "
        f"simulation (step cap {plan.max_steps}) counts as an error."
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


def _figures(ctx, scenes, tr, out, labels) -> list[Figure]:
    center = scenes.center
    finals = [
        J.annotate(seq[-1], center, sec[-1])
        for seq, sec in zip(out["images"], out["sectors"], strict=True)
    ]
    n_ok = sum(v == lab for v, lab in zip(out["verdicts"], labels, strict=True))
    titles = [
        f"{k + 1}: {(v or 'undecided').replace('_', ' ')} ({'ok' if v == lab else 'wrong'})"
        for k, (v, lab) in enumerate(zip(out["verdicts"], labels, strict=True))
    ]
    per_row = 4
    rows = [finals[i : i + per_row] for i in range(0, len(finals), per_row)]
    trows = [titles[i : i + per_row] for i in range(0, len(titles), per_row)]
    png, rel_png = ctx.figure_path("p1_fig13_final_images.png")
    J.save_strip(png, rows, [""] * len(rows), trows)
    figs = [
        Figure(
            rel_png,
            "P1 Fig. 13: final mental images of the simulated obstacle avoidance for the 16 "
            f"setups; the paper's run classified all 16 correctly, this run ({tr.label}, the "
            f"best of this scale's) {n_ok} of {len(finals)}. Green: robot centre; red: the "
            "three frontal sector distances.",
        )
    ]
    k = min(ANIMATED_SETUP, len(finals)) - 1
    frames = [
        J.annotate(im, center, s) for im, s in zip(out["images"][k], out["sectors"][k], strict=True)
    ]
    gif, rel_gif = ctx.figure_path("p1_fig12_avoidance.gif")
    J.save_gif(gif, frames)
    cmds = out["commands"][k]
    shown = J.pick_frames(len(frames), 24)
    labels = [
        f"{j}: ({cmds[j][0]:g}, {cmds[j][1]:g})" if j < len(cmds) else f"{j}: stop" for j in shown
    ]
    strip, rel_strip = ctx.figure_path("p1_fig12_avoidance.png")
    J.save_strip(
        strip,
        [[frames[j] for j in shown[i : i + 8]] for i in range(0, len(shown), 8)],
        [""] * ((len(shown) + 7) // 8),
        [labels[i : i + 8] for i in range(0, len(shown), 8)],
    )
    verdict = out["verdicts"][k] or "undecided"
    figs += [
        Figure(
            rel_gif,
            f"P1 Fig. 12: the simulated obstacle avoidance of setup {k + 1} as an animation "
            f"(training run {tr.label}); verdict {verdict}, {len(frames) - 1} prediction steps.",
        ),
        Figure(
            rel_strip,
            f"P1 Fig. 12: the same simulation frame by frame, with the command chosen from each "
            f"mental image (mm/s); setup {k + 1}, verdict {verdict}.",
        ),
    ]
    return figs


EXPERIMENT = register(
    Experiment(
        id=ID,
        paper="p1",
        title="P1 Figs. 12-13: dead end or passage by simulated obstacle avoidance",
        run=run,
    )
)
