"""The distance fit of P1 Fig. 10: prediction steps over real distance, per setup.

Pure functions on the steps the training runs needed per distance (``nan`` where a simulation
hit the step cap): :func:`column_stats` (mean, min, max over runs), :func:`r_squared` of the
least-squares line, and :func:`extra_steps`, P1 §5's extra step of setup 2 at large distances.
"""

from __future__ import annotations

import re

import numpy as np

FAR_M = 0.60
"""Distances (m) from which on P1 §5's "larger distances" are counted (the upper half of both
setups' ranges, 20-85 cm and 22.5-82.5 cm)."""


def setup_of(name: str) -> int:
    """The setup number (1 or 2) in a distance scene's name, e.g. ``p1-distance-setup2-57.5cm``."""
    m = re.search(r"setup(\d+)", name)
    return int(m.group(1)) if m else 0


def column_stats(steps: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean, min and max of ``steps`` (runs, distances) over runs, ignoring ``nan`` (capped).

    A column without any finite value gives ``nan`` for all three (without numpy's warnings).
    """
    finite = np.isfinite(steps)
    count = finite.sum(axis=0)
    mean = np.where(finite, steps, 0.0).sum(axis=0) / np.maximum(count, 1)
    lo = np.where(finite, steps, np.inf).min(axis=0)
    hi = np.where(finite, steps, -np.inf).max(axis=0)
    none = count == 0
    return (np.where(none, np.nan, mean), np.where(none, np.nan, lo), np.where(none, np.nan, hi))


def r_squared(x: np.ndarray, y: np.ndarray) -> float:
    """R² of the least-squares line of ``y`` on ``x``.

    ``nan`` for fewer than 3 points or a constant ``y`` (no line can be tested then).
    """
    if len(x) < 3 or np.std(y) == 0:
        return float("nan")
    slope, offset = np.polyfit(x, y, 1)
    res = y - (offset + slope * x)
    return float(1.0 - np.sum(res**2) / np.sum((y - y.mean()) ** 2))


def extra_steps(
    d1: np.ndarray, m1: np.ndarray, d2: np.ndarray, m2: np.ndarray, far_m: float = FAR_M
) -> dict:
    """Setup 2's mean steps minus setup 1's interpolated at setup 2's distances (P1 §5).

    Args:
        d1: setup 1's distances (m, increasing).
        m1: setup 1's mean steps per distance (``nan``: every run capped).
        d2: setup 2's distances (m).
        m2: setup 2's mean steps per distance.
        far_m: distances from which on "far" is counted.

    Returns:
        ``{"far": mean difference at d ≥ far_m, "near": at d < far_m, "per_distance":
        [[d, difference], ...]}``; only setup-2 distances inside setup 1's range with finite
        values on both sides count; a mean over nothing is ``nan``.

    Example:
        >>> d = np.array([0.2, 0.4, 0.6, 0.8])
        >>> extra_steps(d, 10 * d, d[1:] - 0.1, 10 * (d[1:] - 0.1) + [0, 0, 1])["far"]
        1.0
    """
    ok1 = np.isfinite(m1)
    rows = []
    if ok1.any():
        lo, hi = d1[ok1].min(), d1[ok1].max()
        rows = [
            [float(d), float(m - np.interp(d, d1[ok1], m1[ok1]))]
            for d, m in zip(d2, m2, strict=True)
            if lo <= d <= hi and np.isfinite(m)
        ]

    def mean(sel: list) -> float:
        return float(np.mean(sel)) if sel else float("nan")

    return {
        "far": mean([v for d, v in rows if d >= far_m]),
        "near": mean([v for d, v in rows if d < far_m]),
        "per_distance": rows,
    }
