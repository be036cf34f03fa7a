"""The figure of P2 Fig. 13 (``p2.fig13``): random poses judged by mental rotation."""

from __future__ import annotations

from typing import Any

import numpy as np

from anticipation.experiments.base import Figure, RunContext
from anticipation.experiments.p2 import _pipeline as P


def center_figure(ctx: RunContext, measured: dict[str, Any]) -> Figure:
    """P2 Fig. 13's figure: the random poses (circled when judged centre), imagined values."""
    scene, center, rand, j = (
        measured["scene"],
        measured["center"],
        measured["rand"],
        measured["judgment"],
    )
    dist, is_c = measured["dist"], measured["is_center"]
    n_rand = len(rand)
    plt = P.pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8))
    ax = axes[0]
    P.draw_circle(ax, scene)
    for (x, y, h), c in zip(rand, is_c[:n_rand], strict=True):
        ax.arrow(x, y, 0.1 * np.cos(h), 0.1 * np.sin(h), head_width=0.03, color="k")
        if c:
            ax.add_patch(plt.Circle((x, y), 0.04, fill=False, color="tab:green", lw=1.5))
    ax.plot(*center, "+", color="tab:red", ms=10)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("random poses; circled = classified centre")
    ax = axes[1]
    steps = np.arange(-5, 6)
    for k in range(min(n_rand, 8)):
        ax.plot(steps, j.frontal[k], "-", lw=1, alpha=0.7, label=f"{dist[k] * 100:.0f} cm")
    ax.plot(steps, j.frontal[n_rand], "k-", lw=2, label="centre")
    ax.set_xlabel("imagined turn step (− right, + left)")
    ax.set_ylabel("frontal sector (px)")
    ax.set_title("imagined frontal values")
    ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    rel = ctx.save_figure(fig, "p2_fig13.png", dpi=120)
    return Figure(
        rel,
        "P2 Fig. 13: the paper's positions classified as centre lie within 10 cm of it; "
        "this run's random poses (arrows: heading; circles: classified centre) and the "
        "imagined frontal values of some of them and of the exact centre.",
    )
