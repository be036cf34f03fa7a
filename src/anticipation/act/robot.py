"""The robot interface the act layer drives, and its adapter to the simulated world.

A robot offers what a real one does: :meth:`Robot.observe` takes a camera picture and
:meth:`Robot.step` executes one wheel-speed command for the protocol's interval (2 s in P1 and
P2) and reports what the robot itself can feel: whether its bumpers were pressed (the "tactile"
signal of P1 §5). Nothing else flows from the robot into perception or planning.

:class:`SimulatedRobot` puts a :class:`~anticipation.world.pioneer.PioneerWorld` behind that
interface: the world's wheel noise acts on every command and its exact contact stops the robot
at a brick. The adapter keeps the ground truth (poses, contacts) in :attr:`SimulatedRobot.truth`
for *scoring only*; the loop (``act.loop``) and the planners never read it.

A real-robot adapter implements the same two methods (e.g. on ARIA: ``observe`` grabs a frame,
``step`` sets the wheel velocities, sleeps 2 s and reads the bumper bits).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from anticipation.world.robot import INTERVAL_S
from anticipation.world.scene import brick_polygons


class Robot(Protocol):
    """What the act loop needs of a robot (real or simulated)."""

    def observe(self) -> np.ndarray:
        """The camera image now, uint8 ``(H, W, 3)``."""
        ...

    def step(self, vl: float, vr: float) -> Feedback:
        """Drive ``(vl, vr)`` mm/s for one interval; return what the robot felt."""
        ...


@dataclass(frozen=True)
class Feedback:
    """What a robot reports after a command: its bumpers (True: pressed during the interval)."""

    bumped: bool


@dataclass
class Truth:
    """Ground truth of a simulated run (scoring only): poses after each step and the contacts.

    Attributes:
        poses: ``(x, y, heading)`` per step, the start first (m, rad).
        contacts: ``{"step", "with"}`` for every interval that touched a brick or the border.
    """

    poses: list[tuple[float, float, float]] = field(default_factory=list)
    contacts: list[dict[str, Any]] = field(default_factory=list)


class SimulatedRobot:
    """:class:`Robot` on a ``PioneerWorld``: real wheel noise, exact contact, truth on the side.

    Args:
        world: the world (scene, camera, seed, ``speed_noise_mm_s``).
        interval_s: duration of one command (default 2 s, P1 and P2).
    """

    def __init__(self, world: Any, interval_s: float = INTERVAL_S) -> None:
        self.world = world
        self.interval_s = float(interval_s)
        p = world.pose
        self.truth = Truth(poses=[(p.x, p.y, p.heading)])

    def observe(self) -> np.ndarray:
        """The world camera's image at the true pose, uint8 ``(H, W, 3)``."""
        return self.world.observe()

    def step(self, vl: float, vr: float) -> Feedback:
        """Execute ``(vl, vr)`` mm/s for one interval with the world's wheel noise."""
        res = self.world.step(float(vl), float(vr), self.interval_s)
        p = res.pose
        self.truth.poses.append((p.x, p.y, p.heading))
        if res.contact:
            self.truth.contacts.append(
                {"step": len(self.truth.poses) - 1, "with": res.contact_with}
            )
        return Feedback(bumped=bool(res.contact))


def far_side(scene: Any) -> tuple[np.ndarray, np.ndarray, float]:
    """Where a passage ends (ground truth): ``(start, u, reach)`` in metres.

    ``u`` is the unit vector from the robot's start position to the centroid of the bricks;
    ``reach`` the largest projection on ``u`` of any brick corner (relative to the start). The
    robot is out the far side when its axis projects beyond ``reach`` (:func:`is_out`).
    """
    start = np.array([scene.robot.x, scene.robot.y])
    corners = np.asarray(brick_polygons(scene.bricks)).reshape(-1, 2) - start
    centroid = corners.mean(axis=0)
    norm = float(np.hypot(*centroid))
    if norm < 1e-9:  # bricks all around the start: "far" means away along the heading
        u = np.array([math.cos(scene.robot.heading), math.sin(scene.robot.heading)])
    else:
        u = centroid / norm
    return start, u, float((corners @ u).max())


def is_out(scene_far: tuple[np.ndarray, np.ndarray, float], pose: tuple[float, ...]) -> bool:
    """Whether the axis at ``pose`` lies beyond the far side ``far_side(scene)``."""
    start, u, reach = scene_far
    return float((np.asarray(pose[:2]) - start) @ u) > reach
