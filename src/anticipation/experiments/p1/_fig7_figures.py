"""Figures of ``p1.fig7``: the mental images beside the world's, their animation, the errors."""

from __future__ import annotations

from typing import Any

import numpy as np

from anticipation.experiments.base import Figure, RunContext
from anticipation.experiments.p1._drawings import save_gif
from anticipation.experiments.p1._fig7_diagnostics import P1_LITERAL


def draw(ctx: RunContext, steps: int, measured: dict[str, Any]) -> list[Figure]:
    """The strip (every second step), the GIF and the per-step error curves of the rollouts.

    ``measured``: :func:`~anticipation.experiments.p1.fig7.measure`'s output (``truth``,
    ``sims``, ``pixel_mse``, ``obstacle``); the first start pose is shown.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    truth, sims = measured["truth"], measured["sims"]
    pixel, obstacle = measured["pixel_mse"], measured["obstacle"]
    rows = [
        ("world (truth)", truth[0]),
        ("raw", sims["raw"][0]),
        ("q=5, s²=0 (P1)", sims[P1_LITERAL][0]),
        ("denoised q=5", sims["q=5"][0]),
    ]
    cols = list(range(0, steps + 1, 2))
    fig, axes = plt.subplots(len(rows), len(cols), figsize=(1.1 * len(cols), 1.25 * len(rows)))
    for r, (name, seq) in enumerate(rows):
        for c, t in enumerate(cols):
            ax = axes[r, c]
            ax.imshow(np.clip(seq[t], 0, 1), cmap="gray_r", vmin=0, vmax=1)
            ax.set_xticks([])
            ax.set_yticks([])
            if r == 0:
                ax.set_title(f"{t}", fontsize=8)
        axes[r, 0].set_ylabel(name, fontsize=7)
    fig.suptitle(f"turn (25, −25) mm/s, steps 0..{steps}", fontsize=9)
    fig.tight_layout()
    strip_rel = ctx.save_figure(fig, "p1_fig7_strip.png", dpi=110)
    gif_path, gif_rel = ctx.figure_path("p1_fig7.gif")
    frames = []
    for t in range(steps + 1):
        row = np.concatenate(
            [np.pad(np.clip(seq[t], 0, 1), 2, constant_values=0.5) for _, seq in rows], axis=1
        )
        big = np.kron(1.0 - row, np.ones((4, 4)))
        frames.append((big * 255).astype(np.uint8))
    # the project's one GIF writer: 0.4 s per frame (imageio's duration is in ms), atomic
    save_gif(gif_path, frames, seconds_per_frame=0.4)
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    x = np.arange(steps + 1)
    for k in sims:
        style = "--" if k in ("raw", "unchanged") else "-"
        axes[0].plot(x, pixel[k], style, label=k)
        axes[1].plot(x, obstacle[k]["vanished_fraction"], style, label=k)
        axes[2].plot(x, obstacle[k]["spurious_per_true"], style, label=k)
    axes[0].set_ylabel("pixel MSE to truth")
    axes[0].set_yscale("log")
    axes[1].set_ylabel("vanished / merged obstacles (fraction)")
    axes[2].set_ylabel("spurious obstacles per true one")
    for ax in axes:
        ax.set_xlabel("prediction step")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    curve_rel = ctx.save_figure(fig, "p1_fig7_errors.png", dpi=110)
    return [
        Figure(
            strip_rel,
            "P1 Fig. 7 showed raw predictions turning to noise within a few "
            "steps and denoised ones staying clean. Here: the world's images (top), the raw "
            "rollout, the q = 5 rollout with P1's unit choice as if predictions were clean "
            "(s² = 0), and the q = 5 rollout with the measured prediction noise s², every "
            "second step.",
        ),
        Figure(gif_rel, "Animation of the same: truth | raw | s² = 0 | denoised (q = 5)."),
        Figure(
            curve_rel,
            "Errors to the truth per step, mean over start poses: pixel MSE, "
            "vanished/merged and spurious obstacles, for raw, q = 0, 1, 5, 20 and 'image "
            "unchanged'.",
        ),
    ]
