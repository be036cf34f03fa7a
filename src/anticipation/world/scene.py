"""Scenes: what the Pioneer world contains (bricks, an optional oval border, the robot's pose).

World frame (DESIGN.md): x forward at heading 0, y left, z up; metres; angles in radians in code
and degrees in files. YAML loading, saving and validation live here too (issue 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

NF_BRICK = (0.240, 0.115, 0.071)
"""German NF brick (Normalformat): length, width, height in metres."""


@dataclass(frozen=True)
class Pose:
    """Robot pose: rotation-axis position ``(x, y)`` (m) and ``heading`` (rad from +x, CCW)."""

    x: float
    y: float
    heading: float


@dataclass(frozen=True)
class Brick:
    """A box on the floor: centre ``(x, y)`` (m), ``yaw`` (rad), ``size`` (l, w, h; m).

    A lying NF brick is ``(0.24, 0.115, 0.071)``, on edge ``(0.24, 0.071, 0.115)``, on end
    ``(0.115, 0.071, 0.24)`` (length along the yaw direction, width across it, height up).
    """

    x: float
    y: float
    yaw: float
    size: tuple[float, float, float] = NF_BRICK

    def corners(self) -> list[tuple[float, float]]:
        """The footprint's four corners (counter-clockwise) in world coordinates."""
        hl, hw = self.size[0] / 2, self.size[1] / 2
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return [
            (self.x + c * dx - s * dy, self.y + s * dx + c * dy)
            for dx, dy in ((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw))
        ]


@dataclass(frozen=True)
class Border:
    """An oval arena border: an ellipse centred at the origin, semi-axes ``a`` (x) and ``b`` (y)."""

    a: float
    b: float
    shape: str = "oval"


@dataclass(frozen=True)
class Scene:
    """A whole scene.

    Attributes:
        name: free text.
        robot: the robot's pose.
        bricks: the obstacles.
        border: the arena border, if any (only the training arenas have one).
        label: optional ground truth, ``"dead_end" | "passage" | "center" | "none"`` or ``None``.
        distance_m: optional ground truth, from the robot's front to the obstacle ahead (m).
        description: free text, e.g. the source figure.
    """

    name: str
    robot: Pose
    bricks: tuple[Brick, ...] = field(default_factory=tuple)
    border: Border | None = None
    label: str | None = None
    distance_m: float | None = None
    description: str = ""
