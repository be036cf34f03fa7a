"""Which obstacles a predictor of the image can know: the in-view counts (evaluation only).

An image-based forward model sees only the start image. Two kinds of true obstacles lie
beyond what it can know: in one step, obstacles that *enter the view* across the image's
border with the movement (whose floor point the start image did not show; :func:`lost_in_view`
with :meth:`~anticipation.experiments.p1._ego_motion.FlatWorldEgoMotion.source_in_view`); in a
turn on the spot, obstacles farther from the robot's centre than the largest circle the square
image holds, which leave the image for part of the turn (:func:`turn_radius_in_view`,
:func:`vanished_in_turn_view`). ``p1.chains`` and ``p1.fig7`` report their shares beside the
issue's targets, which count every obstacle.
"""

from __future__ import annotations

import numpy as np

from anticipation.sensing.obstacles import matched_true


def lost_in_view(
    pred: np.ndarray, truth: np.ndarray, in_view: np.ndarray
) -> tuple[tuple[int, int], tuple[int, int]]:
    """``(lost, true)`` obstacle counts over all true blobs and over those ``in_view``.

    ``pred``, ``truth``: (N, 40, 40); ``in_view``: bool (40, 40), read at each true blob's
    centroid pixel (e.g.
    :meth:`~anticipation.experiments.p1._ego_motion.FlatWorldEgoMotion.source_in_view`).
    Each image pair is matched once for both counts.
    """
    lost = total = lost_in = total_in = 0
    for p, t in zip(pred, truth, strict=True):
        cents, found = matched_true(p, t)
        rows, cols = np.clip(np.rint(cents).astype(int), 0, in_view.shape[0] - 1).T
        keep = in_view[rows, cols]
        lost, total = lost + int((~found).sum()), total + len(found)
        lost_in += int((keep & ~found).sum())
        total_in += int(keep.sum())
    return (lost, total), (lost_in, total_in)


IN_VIEW_MARGIN_PX = 1.0
"""A start obstacle stays in view through a turn on the spot when its centroid lies this far
inside the largest circle about the robot's centre that the image holds (:func:`back_counts`)."""


def turn_radius_in_view(center: tuple[float, float], size: int = 40) -> float:
    """Radius (px) about ``center`` within which an obstacle stays in the image all turn long.

    The largest circle about the robot's centre inside the image, less
    :data:`IN_VIEW_MARGIN_PX`: in a turn on the spot the image content turns about that centre,
    so an obstacle beyond it leaves the image (through a corner or a side) for part of the turn
    and comes back from outside the image, where no image-based predictor can follow it.
    """
    r, c = center
    edge = min(r + 0.5, size - 0.5 - r, c + 0.5, size - 0.5 - c)
    return edge - IN_VIEW_MARGIN_PX


def vanished_in_turn_view(pred: np.ndarray, truth: np.ndarray) -> float:
    """Share of the true blobs of steps 1..T within :func:`turn_radius_in_view` that vanished.

    ``pred``, ``truth``: rollouts of a turn on the spot (S, T + 1, 40, 40); the blobs farther
    from the robot's centre pass through the part of the turn the square image does not hold.
    """
    center, radius = _robot_center_and_radius()
    lost = total = 0
    for p, t in zip(pred, truth, strict=True):
        for step in range(1, t.shape[0]):
            cents, found = matched_true(p[step], t[step])
            inner = np.linalg.norm(cents - center, axis=1) <= radius
            lost += int((inner & ~found).sum())
            total += int(inner.sum())
    return lost / max(total, 1)


def _robot_center_and_radius() -> tuple[np.ndarray, float]:
    """The default retina's robot centre (row, col) and its :func:`turn_radius_in_view`."""
    from anticipation.sensing.retina import Retina

    center = np.asarray(Retina().robot_center)
    return center, turn_radius_in_view(tuple(center))


def back_counts(last: np.ndarray, start: np.ndarray) -> dict[str, float]:
    """How many start obstacles the last images of a full turn hold again, (S, 40, 40) each.

    Returns:
        ``start`` and ``back`` (every start obstacle, and those matched in ``last``), and
        ``start_in_view`` and ``back_in_view`` (the same within :func:`turn_radius_in_view`
        of the robot's centre), ``radius_px`` (that radius).
    """
    center, radius = _robot_center_and_radius()
    out = dict.fromkeys(("start", "back", "start_in_view", "back_in_view"), 0)
    for m, t in zip(last, start, strict=True):
        cents, found = matched_true(m, t)
        inner = np.linalg.norm(cents - center, axis=1) <= radius
        out["start"] += len(found)
        out["back"] += int(found.sum())
        out["start_in_view"] += int(inner.sum())
        out["back_in_view"] += int((found & inner).sum())
    return {**out, "radius_px": radius}
