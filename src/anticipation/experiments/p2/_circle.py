"""P2's world: the circle of bricks, the camera, and the robot's too-close distances.

What the P2 experiments share about the set-up (P2 Fig. 1): the shipped circle scene and its
centre, P2's camera and a world built with it, the per-sector distances the planners' proximity
penalty uses, and the top view of the bricks for figures.
"""

from __future__ import annotations

from typing import Any

import numpy as np

CIRCLE_GROUP = "p2-circle"
"""Scene group of P2's circle of 15 bricks (P2 Fig. 1)."""
FRONT_SECTOR = 0
"""The sector centred on the robot's heading in SectorSensor's numbering."""


def too_close_px() -> np.ndarray:
    """Per-sector "too close" distances [10] px: the p2 exploration protocols' thresholds.

    The sector straight behind (centre bearing beyond ±162°) uses ``near_astern_px``, the others
    ``near_px`` (:func:`anticipation.explore.protocols.sector_nearest`); the planners'
    proximity penalty punishes predicted poses closer than these (P2 §2.6), so that plans stay
    where the exploration itself was allowed to go. With P2's camera (43 and 44 px) that is
    about 0.2 m from a brick ahead, 0.25 m beside, 0.35 m straight behind, and every sector
    value falls below its threshold before the robot touches a brick (with P1's default camera
    the side sectors read 44.5 px anywhere from 0.1 to 0.3 m beside a brick, so the penalty
    could not tell 0.3 m from contact); P2 §3.2's goals (50-65 px) all lie above them.
    """
    from anticipation.explore.protocols import P2TrainExploration
    from anticipation.sensing.sectors import SectorSensor

    b = (SectorSensor.sector_bearings_deg() + 180.0) % 360.0 - 180.0
    b = np.where(b == -180.0, 180.0, b)
    near = float(P2TrainExploration.near_px)
    astern = float(P2TrainExploration.near_astern_px)
    return np.where(np.abs(b) > 162.0, astern, near)


def camera() -> Any:
    """P2's camera (:func:`~anticipation.world.omnicam.p2_camera`), as the protocols use it."""
    from anticipation.world.omnicam import p2_camera

    return p2_camera()


def world(scene: Any, seed: int) -> Any:
    """A :class:`~anticipation.world.pioneer.PioneerWorld` of ``scene`` with P2's camera."""
    from anticipation.world.pioneer import PioneerWorld

    return PioneerWorld(scene, camera=camera(), seed=seed)


def circle_scene() -> Any:
    """The shipped P2 circle scene (P2 Fig. 1)."""
    from anticipation.world.scene import load_scene, shipped_scene_paths

    return load_scene(shipped_scene_paths(CIRCLE_GROUP)[0])


def circle_center(scene: Any) -> tuple[float, float]:
    """Centre of the brick circle (mean of the brick centres), m."""
    xy = np.array([(b.x, b.y) for b in scene.bricks], dtype=np.float64)
    return float(xy[:, 0].mean()), float(xy[:, 1].mean())


def draw_circle(ax: Any, scene: Any) -> None:
    """Draw the scene's bricks (top view, m) on ``ax``."""
    from matplotlib.patches import Polygon

    from anticipation.world.scene import brick_polygons

    for poly in brick_polygons(scene.bricks):
        ax.add_patch(Polygon(poly, closed=True, color="firebrick", alpha=0.8))
