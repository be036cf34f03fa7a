"""Figures of ``p1.fig10``: P1 Fig. 10 (steps over distance) and Fig. 9 (the approach strips)."""

from __future__ import annotations

from typing import Any

import numpy as np

from anticipation.experiments.base import Figure, RunContext
from anticipation.experiments.p1._distance_fit import column_stats
from anticipation.experiments.p1._drawings import annotate, pick_frames, save_gif, save_strip


def draw(
    ctx: RunContext,
    fig9_distances_m: tuple[tuple[int, float], ...],
    strip_frames: int,
    measured: dict[str, Any],
) -> list[Figure]:
    """Fig. 10's plot, and Fig. 9's strip and GIF of training run 0's approach.

    Args:
        ctx: the run context (where the figures go).
        fig9_distances_m: ``(setup, distance)`` of the strips; the nearest scene is shown.
        strip_frames: most frames per strip row.
        measured: :func:`~anticipation.experiments.p1.fig10.measure`'s output.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenes, setups, steps = measured["scenes"], measured["setups"], measured["steps"]
    runs, outs, expected = measured["runs"], measured["outs"], measured["expected"]
    fit = {s: (m["slope"], m["offset"]) for s, m in measured["per_setup"].items()}
    fig, axes = plt.subplots(1, 2, figsize=(8, 3.2), sharey=True)
    for ax, s in zip(axes, (1, 2), strict=True):
        sel = np.flatnonzero(setups == s)
        if len(sel) == 0:
            continue
        order = sel[np.argsort(scenes.distances_m[sel])]
        d = scenes.distances_m[order] * 100
        mean, lo, hi = column_stats(steps[:, order])
        ax.errorbar(
            d,
            mean,
            yerr=[mean - lo, hi - mean],
            fmt="o",
            ms=3,
            capsize=2,
            label=f"mean, min/max over {len(runs)} run(s)",
        )
        slope, offset = fit[s]
        xs = np.array([d.min(), d.max()])
        ax.plot(xs, offset + expected * xs / 100, ":", color="k", label="expected slope (50 mm/s)")
        ax.set_title(f"setup {s}")
        ax.set_xlabel("real distance (cm)")
        ax.legend(fontsize=7)
    axes[0].set_ylabel("prediction steps")
    fig.tight_layout()
    rel = ctx.save_figure(fig, "p1_fig10_distance.png", dpi=110)
    figs = [
        Figure(
            rel,
            "P1 Fig. 10: prediction steps to reach the obstacle versus its real distance; "
            "P1 found the mean linear with nearly the expected slope (dotted, drawn through the "
            "fitted offset) and one extra step for the far lying brick of setup 2. This run: "
            + "; ".join(
                f"setup {s}: slope {fit[s][0]:.1f} steps/m (expected {expected:g})" for s in fit
            )
            + ".",
        )
    ]
    rows, titles, frames = [], [], None
    for s, dist in fig9_distances_m:
        sel = np.flatnonzero(setups == s)
        if len(sel) == 0:
            continue
        i = sel[np.argmin(np.abs(scenes.distances_m[sel] - dist))]
        seq, sec = outs[0]["images"][i], outs[0]["sectors"][i]
        row = [annotate(im, scenes.center, x) for im, x in zip(seq, sec, strict=True)]
        rows.append([row[j] for j in pick_frames(len(row), strip_frames)])
        titles.append(f"setup {s}, {scenes.distances_m[i] * 100:g} cm")
        frames = row if frames is None else frames
    if rows:
        strip, rel_strip = ctx.figure_path("p1_fig9_approach.png")
        save_strip(strip, rows, titles)
        gif, rel_gif = ctx.figure_path("p1_fig9_approach.gif")
        save_gif(gif, frames)
        figs += [
            Figure(
                rel_strip,
                "P1 Fig. 9: mental images of the simulated approach (setup 1 at 60 cm, setup 2 "
                f"at 57.5 cm; training run {runs[0].label}); the simulation stops when the "
                "front sector's distance (red) reaches 7 px from the robot centre (green).",
            ),
            Figure(rel_gif, f"P1 Fig. 9 as an animation: {titles[0]}."),
        ]
    return figs
