"""Obstacles in a retina image, and how two images' obstacles correspond (evaluation).

An *obstacle* is an 8-connected blob of pixels ≥ :data:`THRESHOLD` with at least
:data:`MIN_BLOB_PX` pixels. Predicted and true blobs are matched one-to-one by centroid
(Hungarian assignment, gate :data:`GATE_PX` px): a true blob without a partner has *vanished*
(faded, or merged into a neighbour), a predicted blob without one is *spurious*. The retina's
values are bimodal (exploration frames: median 0.04, 90 % of pixels below 0.24, obstacle pixels at
1.0), so the threshold hardly matters.

These scores compare a mental image with the world's true image: they serve the experiments'
evaluation, never a judgment (the judgments read only the sector distances of the mental image).
"""

from __future__ import annotations

import numpy as np

THRESHOLD = 0.5
MIN_BLOB_PX = 2
GATE_PX = 5.0


def blob_table(image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centroids (K, 2) (row, col) and areas (K,) of the obstacle blobs (module docstring)."""
    from scipy import ndimage

    lab, n = ndimage.label(np.asarray(image) >= THRESHOLD, structure=np.ones((3, 3)))
    if n == 0:
        return np.zeros((0, 2)), np.zeros(0)
    idx = np.arange(1, n + 1)
    sizes = ndimage.sum(np.ones_like(lab), lab, idx)
    cents = np.array(ndimage.center_of_mass(np.ones_like(lab), lab, idx)).reshape(-1, 2)
    keep = sizes >= MIN_BLOB_PX
    return cents[keep], sizes[keep]


def blobs(image: np.ndarray) -> np.ndarray:
    """Centroids (K, 2) (row, col) of the obstacle blobs of a retina image (module docstring)."""
    return blob_table(image)[0]


def _gated_pairs(pred: np.ndarray, true: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One-to-one matches ``(true index, pred index, distance)`` within ``GATE_PX`` (Hungarian)."""
    from scipy.optimize import linear_sum_assignment

    if not (len(true) and len(pred)):
        return np.zeros(0, int), np.zeros(0, int), np.zeros(0)
    d = np.linalg.norm(true[:, None] - pred[None], axis=2)
    r, c = linear_sum_assignment(np.where(d <= GATE_PX, d, 1e6))
    ok = d[r, c] <= GATE_PX
    return r[ok], c[ok], d[r, c][ok]


def match_blobs(pred: np.ndarray, true: np.ndarray) -> dict[str, float]:
    """Match predicted and true blob centroids; count, vanished, spurious, centroid error."""
    _, _, dist = _gated_pairs(pred, true)
    return {
        "true": len(true),
        "pred": len(pred),
        "vanished": len(true) - len(dist),
        "spurious": len(pred) - len(dist),
        "centroid_err_sum": float(dist.sum()),
        "matched": len(dist),
    }
