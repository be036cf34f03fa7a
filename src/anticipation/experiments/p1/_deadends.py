"""Scoring of P1's dead-end / passage verdicts, shared by Figs. 13, 15 and 16.

The 16 set-ups of P1 Fig. 11 (``world/scenes/p1-deadend``) are labelled ``dead_end`` or
``passage`` in their scene files; the judgments never see the labels, :func:`score` compares
their verdicts with them afterwards. :func:`errors_per_q` and :func:`class_summary` count them
per q (Fig. 15), :func:`search_errors` per search depth (Fig. 16), and
:func:`order_comparison` records the depth-first search against the batched one (Fig. 16);
:func:`depth_targets` are Fig. 16's two targets.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from anticipation.errors import ExperimentError
from anticipation.experiments.base import Target

AVOIDANCE_STEP_CAP = {"tiny": 30, "quick": 200, "paper": 200}
"""Step cap per simulated obstacle avoidance (``AvoidancePlan.max_steps``) per scale, the same
for Figs. 13 and 15; P1 needed about 17 steps per set-up. The tiny scale's untrained models
rarely stop, so its cap only bounds the smoke test's time."""
LABELS = ("dead_end", "passage")
GOOD_DEPTHS = (9, 12)
"""P1 Fig. 16's good range of maximum search depths (first, last)."""


def score(verdicts: list[str | None], labels: list[str | None]) -> dict[str, list[int]]:
    """Misclassified set-ups (1-based numbers) by true class; an undecided verdict is an error.

    Returns:
        ``{"dead_end": [...], "passage": [...], "undecided": [...]}``: the set-ups of each true
        class judged wrong, and those without a verdict (also counted under their class).

    Raises:
        ExperimentError: a label is neither ``dead_end`` nor ``passage``.
    """
    out: dict[str, list[int]] = {"dead_end": [], "passage": [], "undecided": []}
    for k, (v, lab) in enumerate(zip(verdicts, labels, strict=True)):
        if lab not in LABELS:
            raise ExperimentError(
                f"P1 dead-end scoring: setup {k + 1} has label {lab!r}; allowed: 'dead_end' or "
                "'passage' "
                "(the scene files of world/scenes/p1-deadend)."
            )
        if v is None:
            out["undecided"].append(k + 1)
        if v != lab:
            out[lab].append(k + 1)
    return out


def verdict_summary(runs: list, outs: list, labels: list[str | None]) -> dict[str, Any]:
    """Per training run, the verdicts, the misclassified set-ups (1-based, sorted), the totals.

    ``runs``: the :class:`~anticipation.experiments.p1._judgments.TrainingRun` of each
    ``run_plan_task`` output in ``outs``.
    """
    wrong = []
    for o in outs:
        e = score(o["verdicts"], labels)
        wrong.append(sorted(e["dead_end"] + e["passage"]))
    return {
        "runs": [r.label for r in runs],
        "errors_per_run": [len(w) for w in wrong],
        "misclassified": {r.label: w for r, w in zip(runs, wrong, strict=True)},
        "runs_all_correct": int(sum(not w for w in wrong)),
        "steps_total_per_run": [int(np.sum(o["steps"])) for o in outs],
        "verdicts": {r.label: list(o["verdicts"]) for r, o in zip(runs, outs, strict=True)},
    }


def errors_per_q(qs: list[int], tasks: list, outs: list, labels: list) -> dict:
    """Per q: the dead-end and passage errors and the steps of each training run.

    Args:
        qs: the q values.
        tasks: ``(q, training run)`` per simulation.
        outs: the simulations' ``run_plan_task`` outputs, in the order of ``tasks``.
        labels: the setups' labels.
    """
    err = {q: {"dead_end": [], "passage": [], "steps": []} for q in qs}
    for (q, _), o in zip(tasks, outs, strict=True):
        e = score(o["verdicts"], labels)
        err[q]["dead_end"].append(len(e["dead_end"]))
        err[q]["passage"].append(len(e["passage"]))
        err[q]["steps"].append(int(np.sum(o["steps"])))
    return err


def class_summary(qs: list[int], err: dict) -> dict:
    """``{"dead_end"|"passage": {"mean"|"min"|"max": [per q]}}`` over the training runs."""
    out = {}
    for cls in ("dead_end", "passage"):
        out[cls] = {k: [] for k in ("mean", "min", "max")}
        for q in qs:
            v = np.array(err[q][cls], dtype=np.float64)
            out[cls]["mean"].append(float(v.mean()))
            out[cls]["min"].append(float(v.min()))
            out[cls]["max"].append(float(v.max()))
    return out


def search_errors(
    outs: list[dict[str, Any]], depths: list[int], labels: list[str | None]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Errors and steps of recursive-search sweeps per training run and maximum depth.

    Args:
        outs: per training run, a ``run_search_task`` output (``depths`` -> verdicts, steps,
            computed steps).
        depths: the maximum depths swept.
        labels: the setups' labels.

    Returns:
        ``(errors, steps, computed)``: misclassified setups (runs, depths), depth-first steps
        summed over the setups (runs, depths), and the steps computed per run for the deepest
        depth (the whole sweep's cost).
    """
    n = len(outs)
    errors = np.zeros((n, len(depths)))
    steps = np.zeros((n, len(depths)), dtype=np.int64)
    computed = np.zeros(n, dtype=np.int64)
    for r, o in enumerate(outs):
        for k, d in enumerate(depths):
            res = o["depths"][d]
            e = score(res["verdicts"], labels)
            errors[r, k] = len(e["dead_end"]) + len(e["passage"])
            steps[r, k] = int(np.sum(res["steps"]))
        computed[r] = int(np.sum(o["depths"][depths[-1]]["computed_steps"]))
    return errors, steps, computed


def order_comparison(timing: dict[str, Any], depth: int, setups: int) -> dict[str, Any]:
    """The report's record of the literal depth-first search against the batched level order.

    ``timing``: ``run_depth_first_task``'s output (per order: verdicts, steps, computed
    steps, wall time) at maximum depth ``depth`` on the first ``setups`` setups. Both orders
    must give the same verdicts and depth-first step counts (``same_verdicts_and_counts``; a
    property of the code, tested in ``tests/simulate/test_search.py``).
    """
    first, level = timing["depth_first"], timing["level"]
    same = first["verdicts"] == level["verdicts"] and np.array_equal(first["steps"], level["steps"])
    return {
        "depth": depth,
        "setups": setups,
        "steps_depth_first": int(np.sum(first["steps"])),
        "steps_level": int(np.sum(level["steps"])),
        "computed_level": int(np.sum(level["computed_steps"])),
        "wall_s_depth_first": round(float(first["wall_s"]), 3),
        "wall_s_level": round(float(level["wall_s"]), 3),
        "same_verdicts_and_counts": bool(same),
    }


def depth_targets(
    depths: list[int], mean_errors: list[float], good_depths: tuple[int, int] = GOOD_DEPTHS
) -> list[Target]:
    """The two targets of the module docstring from the mean error at each swept depth.

    ``good_depths``: P1's good range (first, last), every depth of which must be swept.
    """
    lo, hi = good_depths
    inside = {d: e for d, e in zip(depths, mean_errors, strict=True) if lo <= d <= hi}
    below = {d: e for d, e in zip(depths, mean_errors, strict=True) if d < lo}
    above = {d: e for d, e in zip(depths, mean_errors, strict=True) if d > hi}
    complete = sorted(inside) == list(range(lo, hi + 1))
    missing = sorted(set(range(lo, hi + 1)) - set(inside))
    note = {"depths not swept": missing} if missing else {}
    worst_in = max(inside.values(), default=float("nan"))
    outside = {**below, **above}
    higher = bool(below and above and all(e > worst_in for e in outside.values()))
    return [
        Target(
            f"mean classification error over the 16 setups < 1.0 at every maximum depth {lo}-{hi}",
            measured={"mean error per depth": inside, **note},
            meets=complete and all(e < 1.0 for e in inside.values()),
            paper="< 1.0 for depths 9-12",
            basis="paper",
        ),
        Target(
            f"outside depths {lo}-{hi} the mean error is higher: at every depth swept below "
            f"{lo} and above {hi} (at least one of each) it exceeds the highest at every depth "
            f"{lo}-{hi}",
            measured={
                f"highest at {lo}-{hi}": worst_in,
                "mean error per depth outside": outside,
                **note,
            },
            meets=complete and higher,
            paper="the error increased outside 9-12",
        ),
    ]
