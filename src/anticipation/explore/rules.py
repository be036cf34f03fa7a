"""Velocity sets and the senses-based rules of the exploration protocols (P1 §3.1, P2 §2.2–2.3).

The protocols decide from the robot's own senses, never from ground truth: P1's "too close" rule
reads the retina image (:func:`retina_clearance`), P2's rules read the ten sector distances
(:func:`sector_nearest`). The velocity sets are the papers' command grids.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

SPEED_STEP_MM_S = 20.0
"""Velocity grid step (mm/s): P1 §3.1 and P2 §2.2 use multiples of 20 mm/s."""


# ============================================================================ velocity sets
def p1_velocity_set() -> np.ndarray:
    """P1 §3.1's velocity pairs ``(v_L, v_R) = (20 i, 20 j)`` mm/s, float64 ``(38, 2)``.

    ``i, j`` in ``-3..3`` with ``|i| + |j| > 0`` and ``(i j >= 0 or (|i| < 3 and |j| < 3))``:
    the last condition drops fast turns (opposite signs with one wheel at ±60 mm/s), for which
    P1's MLP failed (P1 §3.3). 48 non-zero pairs minus 10 fast turns = 38.
    """
    out = [
        (SPEED_STEP_MM_S * i, SPEED_STEP_MM_S * j)
        for i in range(-3, 4)
        for j in range(-3, 4)
        if abs(i) + abs(j) > 0 and (i * j >= 0 or (abs(i) < 3 and abs(j) < 3))
    ]
    return np.array(out, dtype=np.float64)


def p2_velocity_set() -> np.ndarray:
    """P2 §2.2's pairs: each wheel in ``-60..60`` mm/s, steps of 20, without (0, 0): ``(48, 2)``."""
    out = [
        (SPEED_STEP_MM_S * i, SPEED_STEP_MM_S * j)
        for i in range(-3, 4)
        for j in range(-3, 4)
        if (i, j) != (0, 0)
    ]
    return np.array(out, dtype=np.float64)


def movement_class(v: np.ndarray) -> np.ndarray:
    """Class of each velocity pair ``(..., 2)``: 1 forward, -1 backward, 0 rotation (P2 §2.2).

    Forward: ``v_L v_R >= 0`` and ``v_L + v_R > 0``; backward: ``v_L v_R >= 0`` and
    ``v_L + v_R < 0``; rotation: ``v_L v_R < 0``. ``(0, 0)`` is class 0 too (not moving).
    """
    v = np.asarray(v, dtype=np.float64)
    prod, total = v[..., 0] * v[..., 1], v[..., 0] + v[..., 1]
    return np.where(prod >= 0, np.sign(total), 0).astype(np.int64)


# ============================================================================ clearances
@dataclass(frozen=True)
class Clearance:
    """Distances (px) from the robot's centre to the nearest obstacle, by direction.

    Attributes:
        front: nearest obstacle within ±54° of the heading (P1: the three frontal sectors).
        side: nearest obstacle at 54°..126° left or right (``min(left, right)``).
        rear: nearest obstacle beyond ±126°.
        nearest: the overall nearest distance.
        nearest_bearing_deg: its bearing (deg, robot frame, + = left, 0 = ahead).
        left: nearest obstacle at 54°..126° on the robot's left.
        right: nearest obstacle at 54°..126° on the robot's right.
    """

    front: float
    side: float
    rear: float
    nearest: float
    nearest_bearing_deg: float
    left: float = math.inf
    right: float = math.inf


@functools.lru_cache(maxsize=16)
def _retina_geometry(h: int, w: int, row: float, col: float) -> tuple[np.ndarray, np.ndarray]:
    rr, cc = np.mgrid[0:h, 0:w].astype(float)
    fwd, left = row - rr, cc - col  # image up = robot forward; image right = robot left
    return np.hypot(fwd, left), np.degrees(np.arctan2(left, fwd))


def retina_clearance(
    frame: np.ndarray, center: tuple[float, float], threshold: float = 0.5
) -> Clearance:
    """P1's view of how close obstacles are, from one retina image (P1 §2, §4.2).

    ``front`` is the minimum of :func:`anticipation.sensing.retina.frontal_sectors` (left,
    front and right 36° sectors, as P1's judgments measure it); ``side``, ``rear`` and
    ``nearest`` use the same pixel distances in the other directions (image up = forward,
    image right = robot left; see :mod:`anticipation.sensing.retina`). Directions without an
    obstacle pixel read ``inf``.

    Args:
        frame: float ``(H, W)`` retina image in [0, 1], 1 = obstacle.
        center: ``(row, col)`` of the robot's centre (``Retina.robot_center``).
        threshold: obstacle threshold, default 0.5 (P1 §4.2's sectors use the same).
    """
    from anticipation.sensing.retina import frontal_sectors

    frame = np.asarray(frame)
    dist, bearing = _retina_geometry(*frame.shape, float(center[0]), float(center[1]))
    obstacle = frame >= threshold
    if not obstacle.any():
        return Clearance(math.inf, math.inf, math.inf, math.inf, 0.0)
    front = float(np.min(frontal_sectors(frame, center, threshold)))
    absb = np.abs(bearing)
    d = np.where(obstacle, dist, np.inf)
    # a sector without obstacle reports its farthest pixel: treat as free
    if not (obstacle & (absb < 54.0)).any():
        front = math.inf
    lateral = (absb >= 54.0) & (absb <= 126.0)
    left = float(np.min(np.where(lateral & (bearing > 0), d, np.inf)))
    right = float(np.min(np.where(lateral & (bearing < 0), d, np.inf)))
    rear = float(np.min(np.where(absb > 126.0, d, np.inf)))
    k = int(np.argmin(d))
    return Clearance(
        front, min(left, right), rear, float(d.flat[k]), float(bearing.flat[k]), left, right
    )


def sector_nearest(
    sectors: np.ndarray, bearings_deg: np.ndarray, near_px: float, near_astern_px: float
) -> tuple[float, float]:
    """P2's "too close" reading of the ten sector distances (P2 §2.2, §2.4).

    Each sector's distance is compared with its threshold: ``near_astern_px`` for the sector
    straight behind (centre beyond ±162°), where the robot's body hides the floor and the
    nearest visible edge of a brick stays at about the same distance for a while, ``near_px``
    for the others.

    Args:
        sectors: float ``(10,)`` distances (camera px).
        bearings_deg: ``(10,)`` centre bearing of each sector (deg, + = left), e.g.
            ``SectorSensor.sector_bearings_deg()``.
        near_px: threshold of the other sectors (px).
        near_astern_px: threshold of the sector straight behind (px).

    Returns:
        ``(urgency, bearing_deg)``: the smallest ratio distance / threshold (``<= 1`` means an
        obstacle is too close) and the centre bearing (deg, in (-180, 180]) of that sector.
    """
    s = np.asarray(sectors, dtype=np.float64)
    b = (np.asarray(bearings_deg, dtype=np.float64) + 180.0) % 360.0 - 180.0
    b = np.where(b == -180.0, 180.0, b)
    thr = np.where(np.abs(b) > 162.0, near_astern_px, near_px)
    ratio = s / thr
    k = int(np.argmin(ratio))
    return float(ratio[k]), float(b[k])
