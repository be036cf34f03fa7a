"""The world's true images of held commands from random start poses in the training arenas.

P1 Figs. 7 and 14 and ``p1.chains`` score mental simulations against what the simulated world
shows under the same commands (evaluation only). Their start poses are drawn in the four
training arenas (``world/scenes/p1-train``, start i in arena i mod 4) by
:func:`~anticipation.world.validation.spin_start_poses` (clear enough to spin, close enough to
see bricks); the world runs without wheel-speed noise, so the truth is exactly the commanded
movement. A pose is used only if every command's run is contact-free and its first image shows
an obstacle (more than :data:`MIN_OBSTACLE_PX` pixels ≥ the obstacle threshold); otherwise the
next pose of the arena is tried.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from anticipation.sensing.obstacles import THRESHOLD

MIN_OBSTACLE_PX = 4
"""A start image must have more than this many obstacle pixels."""
POSES_PER_ARENA = 50
"""Candidate start poses drawn per start before giving up on it."""


def arena_rollouts(
    rng: np.random.Generator, world_seeds: Sequence[int], commands: Sequence[Any], steps: int
) -> tuple[np.ndarray, tuple[float, float]]:
    """The world's images of each command held ``steps`` intervals from each start pose.

    Args:
        rng: draws the candidate start poses (one stream for all starts, in order).
        world_seeds: one world seed per start (camera noise); their number is the number of
            starts S tried.
        commands: C wheel-speed pairs (mm/s), each passed to the world as given (its numeric
            type is kept, so callers keep their exact arithmetic).
        steps: intervals per command.

    Returns:
        ``(images, centre)``: float32 ``(S', C, steps + 1, 40, 40)`` for the S' ≤ S starts that
        found a usable pose, and the retina's robot centre ``(row, col)``.
    """
    from anticipation.sensing.retina import Retina
    from anticipation.world.pioneer import PioneerWorld
    from anticipation.world.scene import load_scene, shipped_scene_paths
    from anticipation.world.validation import spin_start_poses

    paths = shipped_scene_paths("p1-train")
    out, centre = [], None
    for i, seed in enumerate(world_seeds):
        scene = load_scene(paths[i % len(paths)])
        world = PioneerWorld(scene, seed=seed, speed_noise_mm_s=0.0)
        retina = Retina(world.camera)
        centre = retina.robot_center
        for pose in spin_start_poses(scene, rng, POSES_PER_ARENA):
            runs = []
            for c in commands:
                world.reset(pose)
                frames = [retina.process(world.observe())]
                for _ in range(steps):
                    if world.step(*c).contact:
                        break
                    frames.append(retina.process(world.observe()))
                if len(frames) < steps + 1:
                    break
                runs.append(np.stack(frames))
            if len(runs) == len(commands) and (runs[0][0] >= THRESHOLD).sum() > MIN_OBSTACLE_PX:
                out.append(np.stack(runs))
                break
    return np.stack(out).astype(np.float32), centre
