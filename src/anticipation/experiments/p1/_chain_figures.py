"""Figures of ``p1.chains``: one-step losses, a full turn, avoidance beside the world."""

from __future__ import annotations

from typing import Any

import numpy as np

from anticipation.experiments.base import RunContext
from anticipation.experiments.p1._drawings import annotate, save_gif


def one_step_figure(ctx: RunContext, one: dict[str, Any], target: float) -> str:
    """Bar chart: share of true obstacles lost by one step, per exploration command.

    ``one``: :func:`~anticipation.experiments.p1._chain_measures.one_step`'s output; ``target``:
    the most share allowed (a dashed line).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = one["rows"]
    names = [k for k in rows[0] if k != "command"]
    x = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(11, 3.2))
    width = 0.8 / len(names)
    for i, name in enumerate(names):
        ax.bar(x + i * width, [100 * r[name] for r in rows], width, label=name)
    ax.axhline(100 * target, color="k", ls="--", lw=0.8, label=f"target {100 * target:g} %")
    ax.set_xticks(x + 0.4 - width / 2)
    ax.set_xticklabels([f"{r['command'][0]:g},{r['command'][1]:g}" for r in rows], rotation=90)
    ax.set_ylabel("obstacles lost in one step (%)")
    ax.set_xlabel("command (v_L, v_R) mm/s")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return ctx.save_figure(fig, "p1_chains_one_step.png")


def full_turn_figure(ctx: RunContext, turn: dict[str, Any]) -> str:
    """Strip of the full turn (world above, mental below) and the lost-share curve."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    mental, truth = turn["mental"][0], turn["truth"][0]
    cols = list(range(0, mental.shape[0], 6))
    fig = plt.figure(figsize=(1.2 * len(cols) + 3.5, 2.8))
    grid = fig.add_gridspec(2, len(cols) + 3)
    for j, t in enumerate(cols):
        for i, (img, what) in enumerate(((truth[t], "world"), (mental[t], "mental"))):
            ax = fig.add_subplot(grid[i, j])
            ax.imshow(1 - np.clip(img, 0, 1), cmap="gray", vmin=0, vmax=1)
            ax.set_xticks([])
            ax.set_yticks([])
            if j == 0:
                ax.set_ylabel(what, fontsize=7)
            if i == 0:
                ax.set_title(f"step {t}", fontsize=7)
    ax = fig.add_subplot(grid[:, len(cols) :])
    ax.plot(100 * np.asarray(turn["lost_vs_world_per_step"]))
    ax.set_xlabel("step")
    ax.set_ylabel("true obstacles lost (%)")
    ax.set_title(
        f"back at the start: {100 * turn['back_share']:.0f} % "
        f"({100 * turn['back_share_in_view']:.0f} % of those in view all turn)",
        fontsize=8,
    )
    fig.tight_layout()
    return ctx.save_figure(fig, "p1_chains_full_turn.png")


def mass_budget_figure(ctx: RunContext, mass: dict[str, Any]) -> str:
    """The (25, −25) mass-budget map and the budget percentiles of every spin command."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(8.5, 3.6))
    im = left.imshow(mass["map"], cmap="RdBu_r", vmin=0, vmax=2)
    fig.colorbar(im, ax=left, fraction=0.046, label="weight sent")
    cmd = mass["map_command"]
    left.set_title(f"mass budget, ({cmd[0]:g}, {cmd[1]:g}) mm/s", fontsize=8)
    left.set_xticks([])
    left.set_yticks([])
    spin = [r for r in mass["rows"] if r["command"][0] == -r["command"][1]]
    x = np.arange(len(spin))
    for key, style in (("p10", "v"), ("median", "o"), ("p90", "^")):
        right.plot(x, [r[key] for r in spin], style, label=key)
    right.axhline(1.0, color="k", lw=0.6)
    right.set_xticks(x, [f"{r['command'][0]:g}" for r in spin], fontsize=7)
    right.set_xlabel("spin command v_L (mm/s; v_R = -v_L)")
    right.set_ylabel("mass budget")
    right.legend(fontsize=7)
    fig.tight_layout()
    return ctx.save_figure(fig, "p1_chains_mass_budget.png")


def avoidance_gif(ctx: RunContext, run: dict[str, Any]) -> str:
    """GIF of the imagined avoidance run (left) beside the world's images (right).

    ``run``: :func:`~anticipation.experiments.p1._chain_measures.avoidance_beside_world`'s
    output. Returns the GIF's path relative to the output directory.
    """
    mental, true, center = run["mental"], run["true"], run["center"]
    frames = [
        np.concatenate([annotate(mental[t], center), annotate(true[t], center)], axis=1)
        for t in range(len(true))
    ]
    frames.append(frames[-1])  # the verdict's frame held once more (a GIF of >= 2 frames)
    path, rel = ctx.figure_path("p1_chains_avoidance_vs_world.gif")
    save_gif(path, frames)
    return rel
