"""How far an omnidirectional image has turned: the angular shift between two retina images.

A turn on the spot rotates the omnidirectional image about its centre. The darkness of the ring
between ``R_IN`` and ``R_OUT`` pixels from the centre, per 1° of azimuth and smoothed (Gaussian,
σ = 2°), gives an angular profile; the rotation from image ``a`` to image ``b`` is
the circular shift that best aligns the two profiles, refined to a fraction of a degree by a
parabola through the correlation peak. Used by P1 Fig. 7 and ``p1.chains`` to measure how fast
a mental turn turns compared with the world (evaluation only: it reads the simulated truth).
"""

from __future__ import annotations

from typing import Any

import numpy as np

SIZE = 40
R_IN, R_OUT = 8.0, 20.0
BINS = 360
SMOOTH_DEG = 2.0

_ANGLES = np.radians(np.arange(BINS) * 360.0 / BINS)
_RADII = np.arange(R_IN, R_OUT + 1e-9, 0.5)
# polar sampling grid (row, col) in array coordinates; the image centre is at (19.5, 19.5)
_ROWS = (SIZE / 2 - 0.5) + _RADII[:, None] * np.sin(_ANGLES)[None]
_COLS = (SIZE / 2 - 0.5) + _RADII[:, None] * np.cos(_ANGLES)[None]
_HALF = int(3 * SMOOTH_DEG)
_KERNEL = np.exp(-0.5 * (np.arange(-_HALF, _HALF + 1) / SMOOTH_DEG) ** 2)
_KERNEL /= _KERNEL.sum()


def ring_profile(image: np.ndarray) -> np.ndarray:
    """Mean darkness per degree of azimuth in the ring, smoothed, mean removed -> (360,).

    The image is sampled bilinearly on a polar grid (radii ``R_IN``..``R_OUT`` in 0.5 px steps,
    1° apart), so every degree gets the same number of samples.
    """
    from scipy import ndimage

    img = np.asarray(image, dtype=np.float64)
    polar = ndimage.map_coordinates(img, [_ROWS, _COLS], order=1, mode="constant")
    p = polar.mean(axis=0)
    p = np.convolve(np.concatenate([p[-_HALF:], p, p[:_HALF]]), _KERNEL, "valid")
    return p - p.mean()


def rotation_deg(a: np.ndarray, b: np.ndarray) -> float:
    """The rotation (degrees, in [−180, 180), image-clockwise positive) that maps ``a`` to ``b``."""
    pa, pb = ring_profile(a), ring_profile(b)
    corr = np.real(np.fft.ifft(np.conj(np.fft.fft(pa)) * np.fft.fft(pb)))
    k = int(np.argmax(corr))
    lo, mid, hi = corr[k - 1], corr[k], corr[(k + 1) % BINS]
    curv = lo - 2 * mid + hi
    frac = 0.5 * (lo - hi) / curv if curv != 0 else 0.0
    return float((k + frac + 180) % 360 - 180)


def step_rotations(frames: np.ndarray) -> np.ndarray:
    """Rotation of each step of image sequences (S, T + 1, 40, 40) -> (S, T) degrees."""
    s, t1 = frames.shape[:2]
    return np.array(
        [[rotation_deg(frames[i, t], frames[i, t + 1]) for t in range(t1 - 1)] for i in range(s)]
    )


def lead_deg(pred: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Per step, the median over sequences of the rotation from the truth to the prediction.

    ``pred``, ``truth``: (S, T + 1, 40, 40) -> (T + 1,); positive: the prediction has turned
    further than the world.
    """
    return np.array(
        [
            np.median([rotation_deg(truth[i, t], pred[i, t]) for i in range(pred.shape[0])])
            for t in range(pred.shape[1])
        ]
    )


def turn_rates(
    truth: np.ndarray, one_step: np.ndarray, rollouts: dict[str, np.ndarray]
) -> dict[str, Any]:
    """How fast the world, one forward step and the chained rollouts turn (degrees).

    Args:
        truth: the world's images (S, T + 1, 40, 40).
        one_step: ``one_step[:, t + 1]`` predicted by one forward step from ``truth[:, t]``.
        rollouts: chained rollouts by name (S, T + 1, 40, 40).

    Returns:
        ``per_step``: median over starts of the mean rotation per step (:func:`step_rotations`;
        one forward step measured against the true image it came from); ``lead_at_step``: how
        far each rollout has turned beyond the world at steps 5, 10, 15 and 20 (median over
        starts, :func:`lead_deg`). A lead of about 20° at the ring's radius of ~15 px is ~5 px,
        the matching gate: from there on, blobs that stay distinct still count as vanished.
    """

    def rate(frames: np.ndarray) -> float:
        return float(np.median(step_rotations(frames).mean(axis=1)))

    from_truth = np.array(
        [
            [rotation_deg(truth[i, t], one_step[i, t + 1]) for t in range(truth.shape[1] - 1)]
            for i in range(truth.shape[0])
        ]
    )
    checkpoints = [t for t in (5, 10, 15, 20) if t < truth.shape[1]]
    return {
        "per_step": {
            "world": rate(truth),
            "one forward step from the truth": float(np.median(from_truth.mean(axis=1))),
            **{k: rate(v) for k, v in rollouts.items()},
        },
        "lead_at_step": {
            k: dict(
                zip(map(str, checkpoints), lead_deg(v, truth)[checkpoints].tolist(), strict=True)
            )
            for k, v in rollouts.items()
        },
    }
