"""The Pioneer 2-AT's footprint and camera position: geometry both the scene and the robot need.

Apart from :mod:`anticipation.world.robot` (kinematics and contact) so that
:mod:`anticipation.world.scene` can check that the robot's start pose fits the arena without
importing the robot module, which imports the scene (an import cycle before this module).
Dimensions from ARIA's robot parameter file ``params/p2at.p`` (RobotLength 626, RobotWidth 505
mm; see :mod:`anticipation.world.robot`).
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

PIONEER_LENGTH = 0.626
"""Footprint length with bumpers (m), ARIA ``p2at.p`` RobotLength."""
PIONEER_WIDTH = 0.505
"""Footprint width (m), ARIA ``p2at.p`` RobotWidth."""
CAMERA_OFFSET = 0.12
"""Distance (m) of the camera's optical axis in front of the rotation axis (P2 §2.1)."""

_HL, _HW = PIONEER_LENGTH / 2, PIONEER_WIDTH / 2


class _Pose(Protocol):
    x: float
    y: float
    heading: float


def robot_polygon(pose: _Pose) -> np.ndarray:
    """The footprint's corners ``(4, 2)`` (m): front-left, rear-left, rear-right, front-right."""
    c, s = math.cos(pose.heading), math.sin(pose.heading)
    x, y = pose.x, pose.y
    ax, ay, bx, by = c * _HL, s * _HL, -s * _HW, c * _HW  # half-length and half-width vectors
    return np.array(
        [
            [x + ax + bx, y + ay + by],
            [x - ax + bx, y - ay + by],
            [x - ax - bx, y - ay - by],
            [x + ax - bx, y + ay - by],
        ]
    )


def camera_position(pose: _Pose) -> tuple[float, float]:
    """The camera's optical axis on the floor, ``CAMERA_OFFSET`` ahead of the axis (m)."""
    return (
        pose.x + CAMERA_OFFSET * math.cos(pose.heading),
        pose.y + CAMERA_OFFSET * math.sin(pose.heading),
    )
