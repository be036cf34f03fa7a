"""Figures of ``p1.chains``: one-step losses, a full turn, avoidance beside the world."""

from __future__ import annotations

from typing import Any

import numpy as np

from anticipation.experiments.base import RunContext

VALIDATION_PASSAGE = "validation-deadend-corridor-1"
"""The validation set-up whose imagined avoidance run is shown beside the world's."""


def one_step_figure(ctx: RunContext, one: dict[str, Any]) -> str:
    """Bar chart: share of true obstacles lost by one step, per exploration command."""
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
    ax.axhline(2.0, color="k", ls="--", lw=0.8, label="target 2 %")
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
    ax.set_title(f"back at the start: {100 * turn['back_share']:.0f} %", fontsize=8)
    fig.tight_layout()
    return ctx.save_figure(fig, "p1_chains_full_turn.png")


def avoidance_beside_world(ctx: RunContext, sim: Any, max_steps: int = 60) -> dict[str, Any]:
    """Simulate P1 §4.2's avoidance from a validation passage, then drive it in the world.

    Returns:
        ``{"gif": relative path, "values": {...}}``: the mental verdict and steps, and per step
        the share of the world's obstacles the mental image lost.
    """
    from anticipation.experiments.p1._judgments import annotate, gif_bytes
    from anticipation.experiments.p1.chains import lost_share
    from anticipation.sensing.retina import Retina
    from anticipation.simulate.plans import AvoidancePlan, retina_sectors
    from anticipation.world.pioneer import PioneerWorld
    from anticipation.world.validation import validation_deadends

    scene = next(s for s in validation_deadends() if s.name == VALIDATION_PASSAGE)
    world = PioneerWorld(scene, seed=ctx.seed_for("p1.chains", "avoidance"), speed_noise_mm_s=0.0)
    retina = Retina(world.camera)
    start = retina.process(world.observe())
    sectors = retina_sectors(center=retina.robot_center)
    res = AvoidancePlan(max_steps=max_steps).run(sim, start[None], sectors, keep=True)
    mental, cmds = res.images[0], res.commands[0]
    true = [start]
    for c in cmds:
        if world.step(*c).contact:
            break
        true.append(retina.process(world.observe()))
    true = np.stack(true)
    n = len(true)
    lost = [lost_share(mental[t : t + 1], true[t : t + 1]) for t in range(n)]
    frames = [
        np.concatenate(
            [annotate(mental[t], retina.robot_center), annotate(true[t], retina.robot_center)],
            axis=1,
        )
        for t in range(n)
    ]
    frames.append(frames[-1])  # the verdict's frame held once more (a GIF of >= 2 frames)
    path, rel = ctx.figure_path("p1_chains_avoidance_vs_world.gif")
    from anticipation._atomic import write_bytes_atomic

    write_bytes_atomic(path, gif_bytes(frames))
    return {
        "gif": rel,
        "values": {
            "scene": scene.name,
            "verdict": res.verdicts[0],
            "steps": int(res.steps[0]),
            "world_steps_without_contact": n - 1,
            "lost_share_per_step": [a / max(b, 1) for a, b in lost],
        },
    }
