"""Figures of ``p1.fig14``: obstacles emerging out of noise versus q, and one example."""

from __future__ import annotations

from typing import Any

import numpy as np

from anticipation.experiments.base import Figure, RunContext
from anticipation.experiments.p1._drawings import annotate, save_strip


def curves(ctx: RunContext, qs: list[int], summary: dict, near_px: float) -> Figure:
    """Emerged (and near, and spurious) blobs per prediction step versus q.

    ``summary``: per count, ``{"mean"|"min"|"max": [per q]}`` over the training runs.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.5, 3))
    m = np.array(summary["emerged"]["mean"])
    err = [m - np.array(summary["emerged"]["min"]), np.array(summary["emerged"]["max"]) - m]
    ax.errorbar(qs, m, yerr=err, fmt="o-", ms=3, capsize=2, label="emerged")
    ax.plot(qs, summary["emerged_near"]["mean"], "s--", ms=3, label=f"emerged ≤ {near_px:g} px")
    ax.plot(qs, summary["spurious"]["mean"], "^:", ms=3, label="spurious (one-to-one)")
    ax.set(xlabel="q (principal components)", ylabel="blobs per prediction step")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return Figure(
        ctx.save_figure(fig, "p1_fig14_emerging_vs_q.png"),
        "Obstacles emerging out of noise in rollouts of a turn from training-arena poses: "
        "emerged blobs per step versus q (mean over runs, bars min/max), those near the robot, "
        "and all spurious blobs of the one-to-one matching. P1: too large a q lets new "
        "obstacles appear.",
    )


def sequence(
    ctx: RunContext, example: Any, truth: np.ndarray, centre: Any, near_px: float
) -> Figure:
    """The mental images around the example's emerged blob (red ring) above the world's.

    ``example``: ``(key, run label, rollout (S, T + 1, 40, 40), (start, step, row, col))`` or
    ``None`` (then the world's images are shown twice, without a ring).
    """
    key, label, pred, (s, t, r, c) = example or ((False, None), "", truth, (0, 1, None, None))
    q = key[1]
    cols = list(range(max(t - 3, 0), min(t + 3, truth.shape[1] - 1) + 1))
    rows = [[annotate(seq[s, k], centre) for k in cols] for seq in (pred, truth)]
    if r is not None:  # a red ring around the emerged blob
        a, rad = np.meshgrid(np.linspace(0, 2 * np.pi, 90), [2.8, 3.0, 3.2])
        rr = np.clip(np.rint((r + 0.5 + rad * np.cos(a)) * 8).astype(int), 0, 319)
        cc = np.clip(np.rint((c + 0.5 + rad * np.sin(a)) * 8).astype(int), 0, 319)
        rows[0][cols.index(t)][rr, cc] = (220, 0, 0)
    path, rel = ctx.figure_path("p1_fig14_sequence.png")
    head = "no emerged blob" if example is None else f"{label} q = {q}"
    save_strip(path, rows, [head, "world"], [[f"step {k}" for k in cols]] * 2)
    return Figure(
        rel,
        "P1 Fig. 14 showed an obstacle emerging out of noise. Here: the mental images around the "
        "first emerged blob (red ring) at the largest q where one occurred, one within "
        f"{near_px:g} px of the robot if any (top); the world's images below.",
    )
