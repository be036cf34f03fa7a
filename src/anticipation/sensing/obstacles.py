"""Obstacles in a retina image, and how two images' obstacles correspond (evaluation).

An *obstacle* is an 8-connected blob of pixels ≥ :data:`THRESHOLD` with at least
:data:`MIN_BLOB_PX` pixels. Predicted and true blobs are matched one-to-one by centroid
(Hungarian assignment, gate :data:`GATE_PX` px): a true blob without a partner has *vanished*
(faded, or merged into a neighbour), a predicted blob without one is *spurious*. The retina's
values are bimodal (obstacle pixels near 1, free floor near 0), so the threshold hardly matters
(``docs/results/p1.md`` gives the measured distribution).

Scores of whole rollouts compare image sequences ``(S, T + 1, 40, 40)`` (S start poses, steps
0..T) with the world's true images, step by step: :func:`obstacle_curve` (per-step counts),
:func:`vanished_by_size` (by blob area), :func:`vanished_kinds` (faded or merged),
:func:`faded_where` (forward step or denoiser) and :func:`count_emerged` (blobs that emerged
out of noise). These scores compare a mental image with the
world's true image: they serve the experiments' evaluation, never a judgment (the judgments read
only the sector distances of the mental image).
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np

THRESHOLD = 0.5
MIN_BLOB_PX = 2
GATE_PX = 5.0
SIZE_CLASSES = ((2, 8, "2-7 px"), (8, 16, "8-15 px"), (16, 10**6, ">= 16 px"))
"""Blob-area classes ``(lowest, beyond, name)`` in retina pixels of :func:`vanished_by_size`."""
FADE_RADIUS_PX = 2
"""A vanished blob has *faded* when the image stays below :data:`THRESHOLD` this close to its
centroid (a square of side ``2 * FADE_RADIUS_PX + 1``)."""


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


def matched_true(pred: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The true image's blob centroids (K, 2) and, per blob, whether ``pred`` has its partner.

    The same one-to-one matching as :func:`match_blobs`, for one image pair (40, 40).
    """
    cents = blobs(truth)
    rows, _, _ = _gated_pairs(blobs(pred), cents)
    found = np.zeros(len(cents), bool)
    found[rows] = True
    return cents, found


def lost_share(pred: np.ndarray, truth: np.ndarray) -> tuple[int, int]:
    """``(lost, true)`` obstacle counts of predictions against true images (both (N, 40, 40)).

    ``lost`` sums :func:`match_blobs`' *vanished* over the N image pairs, ``true`` their true
    blobs.
    """
    lost = total = 0
    for p, t in zip(pred, truth, strict=True):
        m = match_blobs(blobs(p), blobs(t))
        lost += m["vanished"]
        total += m["true"]
    return lost, total


def obstacle_curve(pred: np.ndarray, truth: np.ndarray) -> dict[str, Any]:
    """Obstacle-level errors of rollouts ``pred`` against ``truth`` per step (both (S, T+1, ...)).

    Returns:
        Per step t = 0..T, summed over the S starts: ``count_true``, ``count_pred`` (blobs),
        ``vanished_fraction`` and ``spurious_per_true`` (per true blob), ``centroid_err_px``
        (mean over matched pairs); and over steps 1..T: ``vanished_total``, ``true_total``.
    """
    keys = ("true", "pred", "vanished", "spurious", "matched", "centroid_err_sum")
    per_step = {k: np.zeros(pred.shape[1]) for k in keys}
    for s in range(pred.shape[0]):
        for t in range(pred.shape[1]):
            m = match_blobs(blobs(pred[s, t]), blobs(truth[s, t]))
            for k in keys:
                per_step[k][t] += m[k]
    tot = np.maximum(per_step["true"], 1)
    return {
        "count_true": per_step["true"].tolist(),
        "count_pred": per_step["pred"].tolist(),
        "vanished_fraction": (per_step["vanished"] / tot).tolist(),
        "spurious_per_true": (per_step["spurious"] / tot).tolist(),
        "centroid_err_px": (
            per_step["centroid_err_sum"] / np.maximum(per_step["matched"], 1)
        ).tolist(),
        "vanished_total": float(per_step["vanished"][1:].sum()),
        "true_total": float(per_step["true"][1:].sum()),
    }


def vanished_rate(curve: dict[str, Any]) -> float:
    """Share of the true blobs over steps 1..T that vanished, from an :func:`obstacle_curve`."""
    return curve["vanished_total"] / max(curve["true_total"], 1.0)


def _true_blobs_matched(pred: np.ndarray, truth: np.ndarray) -> Iterator[tuple[Any, ...]]:
    """Per start s and step t = 1..T: ``(s, t, centroids, areas, found)`` of the true blobs.

    ``found`` marks the true blobs matched by a predicted one (as in :func:`match_blobs`).
    """
    for s in range(pred.shape[0]):
        for t in range(1, pred.shape[1]):
            cents, sizes = blob_table(truth[s, t])
            found = np.zeros(len(cents), dtype=bool)
            found[_gated_pairs(blobs(pred[s, t]), cents)[0]] = True
            yield s, t, cents, sizes, found


def vanished_by_size(pred: np.ndarray, truth: np.ndarray) -> dict[str, dict[str, Any]]:
    """Share of true blobs left unmatched, per blob area class, over steps 1..T of all starts.

    ``pred``, ``truth``: (S, T + 1, 40, 40). Same matching as :func:`match_blobs`; far bricks
    are the small blobs, so this separates "far obstacles fade" from "near ones merge".
    Classes: :data:`SIZE_CLASSES`; a class without true blobs has ``vanished_fraction`` None.
    """
    counts = {name: [0, 0] for _, _, name in SIZE_CLASSES}
    for _, _, _, sizes, found in _true_blobs_matched(pred, truth):
        for lo, hi, name in SIZE_CLASSES:
            sel = (sizes >= lo) & (sizes < hi)
            counts[name][0] += int(sel.sum())
            counts[name][1] += int((sel & ~found).sum())
    return {
        name: {"true_blobs": n, "vanished_fraction": v / n if n else None}
        for name, (n, v) in counts.items()
    }


def _faded_at(image: np.ndarray, r: int, c: int) -> bool:
    """``image`` stays below ``THRESHOLD`` near pixel (r, c) (:data:`FADE_RADIUS_PX`)."""
    k = FADE_RADIUS_PX
    return bool(image[max(r - k, 0) : r + k + 1, max(c - k, 0) : c + k + 1].max() < THRESHOLD)


def vanished_kinds(pred: np.ndarray, truth: np.ndarray) -> dict[str, float | int]:
    """Why true blobs went unmatched, over steps 1..T of all starts: *faded* or *merged*.

    ``pred``, ``truth``: (S, T + 1, 40, 40). A true blob left unmatched (as in
    :func:`match_blobs`) has *faded* when the prediction stays below ``THRESHOLD`` within
    :data:`FADE_RADIUS_PX` of its centroid; otherwise the prediction is dark there but its blob
    did not match: it merged with a neighbour (one predicted blob for two true ones, its
    centroid between them) or moved more than ``GATE_PX``. Fractions of all true blobs.
    """
    faded = merged = total = 0
    for s, t, cents, _, found in _true_blobs_matched(pred, truth):
        total += len(cents)
        for r, c in np.rint(cents[~found]).astype(int):
            if _faded_at(pred[s, t], r, c):
                faded += 1
            else:
                merged += 1
    n = max(total, 1)
    return {"true_blobs": total, "faded": faded / n, "merged_or_moved": merged / n}


def faded_where(pre: np.ndarray, post: np.ndarray, truth: np.ndarray) -> dict[str, float | int]:
    """In a denoised rollout, did a faded obstacle fade in the forward step or in the denoiser?

    ``post``: the rollout (S, T + 1, 40, 40); ``pre``: the same steps before denoising (the
    forward model's prediction from ``post[:, t − 1]``; ``pre[:, 0]`` unused); ``truth``: the
    world's images. For every true blob at steps 1..T that :func:`vanished_kinds` counts as
    *faded* (``post`` below ``THRESHOLD`` near its centroid), it is *lost in the forward step*
    when ``pre`` is below ``THRESHOLD`` there too, and *erased by the denoiser* when ``pre`` was
    still dark there. Fractions of all true blobs.
    """
    fwd = den = total = 0
    for s, t, cents, _, found in _true_blobs_matched(post, truth):
        total += len(cents)
        for r, c in np.rint(cents[~found]).astype(int):
            if not _faded_at(post[s, t], r, c):
                continue  # dark in the rollout: merged or moved, not faded
            if _faded_at(pre[s, t], r, c):
                fwd += 1
            else:
                den += 1
    n = max(total, 1)
    return {"true_blobs": total, "faded_in_forward_step": fwd / n, "erased_by_denoiser": den / n}


def _dark_near(image: np.ndarray, cents: np.ndarray) -> np.ndarray:
    """For each centroid (K, 2): does ``image`` have an obstacle pixel within ``GATE_PX``?"""
    from scipy import ndimage

    dark = np.asarray(image) >= THRESHOLD
    if not (len(cents) and dark.any()):
        return np.zeros(len(cents), dtype=bool)
    dist = ndimage.distance_transform_edt(~dark)  # to the nearest obstacle pixel
    r, c = np.clip(np.rint(cents).astype(int), 0, np.array(dark.shape) - 1).T
    return dist[r, c] <= GATE_PX


def count_emerged(
    pred: np.ndarray, truth: np.ndarray, centre: tuple[float, float], near_px: float = 20.0
) -> dict[str, Any]:
    """Blobs of rollouts ``pred`` that emerged out of noise, against ``truth`` (P1 Fig. 14).

    A predicted blob at step t ≥ 1 has *emerged* when no obstacle pixel lies within
    :data:`GATE_PX` of its centroid, neither in the true image at step t nor in the predicted
    image at step t − 1 (pixels, not centroids: a brick's centroid can lie farther than the
    gate from its edge). ``pred``, ``truth``: (S, T + 1, 40, 40).

    Returns:
        ``emerged`` (S, T) counts at steps 1..T, ``emerged_near`` (S, T) those within
        ``near_px`` of ``centre`` (row, col), ``spurious`` (S, T) of the one-to-one matching
        (:func:`match_blobs`, which also counts blobs moved past the gate), ``blobs`` (S, T)
        all predicted blobs, and ``events``: ``(start, step, row, col)`` of every emerged blob.
    """
    s_n, t_n = pred.shape[0], pred.shape[1] - 1
    out = {k: np.zeros((s_n, t_n)) for k in ("emerged", "emerged_near", "spurious", "blobs")}
    events = []
    for s in range(s_n):
        for t in range(1, t_n + 1):
            cents = blob_table(pred[s, t])[0]
            true = blob_table(truth[s, t])[0]
            new = ~_dark_near(truth[s, t], cents) & ~_dark_near(pred[s, t - 1], cents)
            dist = np.linalg.norm(cents - np.asarray(centre), axis=1).reshape(-1)
            out["emerged"][s, t - 1] = new.sum()
            out["emerged_near"][s, t - 1] = (new & (dist <= near_px)).sum()
            out["spurious"][s, t - 1] = match_blobs(cents, true)["spurious"]
            out["blobs"][s, t - 1] = len(cents)
            events += [(s, t, float(r), float(c)) for r, c in cents[new]]
    out["events"] = events
    return out
