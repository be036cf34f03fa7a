"""Estimate an omnidirectional camera's mirror centre and rim radius from its frames.

The mirror's image is a bright disc (the floor, the walls, the obstacles) in a dark surround (the
camera housing, a black background); its rim is the disc's edge. :func:`fit_mirror_rim` fits a
circle to that edge in the mean of a few frames; :func:`estimate_mirror` reads the frames from a
bag, one at a time (``anticipation calibrate-mirror``). The result is the calibration file that
:meth:`~anticipation.explore.rosbag_geometry.CameraGeometry.from_file` and ``import-bag
--camera`` read.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from anticipation.errors import ImportBagError

__all__ = ["MirrorFit", "fit_mirror_rim", "estimate_mirror"]


@dataclass(frozen=True)
class MirrorFit:
    """A circle fitted to the mirror's rim.

    Attributes:
        center_px: ``(u, v)`` (px).
        radius_px: the rim's radius (px).
        rms_px: root-mean-square distance of the rim points kept from the circle (px).
        n_points: rim points kept (the image border, where the mirror is cut off, is left out).
    """

    center_px: tuple[float, float]
    radius_px: float
    rms_px: float
    n_points: int


def _otsu(values: np.ndarray) -> float:
    """Otsu's threshold of grey values (0-255) that best splits them into two classes."""
    hist, edges = np.histogram(values, bins=256, range=(0.0, 256.0))
    p = hist.astype(np.float64) / max(hist.sum(), 1)
    mids = 0.5 * (edges[:-1] + edges[1:])
    w0 = np.cumsum(p)
    m0 = np.cumsum(p * mids)
    mt = m0[-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        between = (mt * w0 - m0) ** 2 / (w0 * (1.0 - w0))
    between[~np.isfinite(between)] = -1.0
    return float(edges[int(np.argmax(between)) + 1])


def _circle(u: np.ndarray, v: np.ndarray) -> tuple[float, float, float]:
    """Least-squares (Kasa) circle through points: ``(u0, v0, r)``."""
    a = np.stack([2 * u, 2 * v, np.ones_like(u)], axis=1)
    b = u**2 + v**2
    (u0, v0, c), *_ = np.linalg.lstsq(a, b, rcond=None)
    return float(u0), float(v0), float(math.sqrt(max(c + u0**2 + v0**2, 0.0)))


def fit_mirror_rim(grey: np.ndarray) -> MirrorFit:
    """Estimate the mirror's centre and rim radius from a (mean) grey image.

    The mirror's disc is brighter than what surrounds it (the camera housing, a dark
    background): the image is split at Otsu's threshold, holes (the lens's own reflection, the
    robot's body) are filled, the largest bright region is kept, its outline (without the
    image border, where the mirror may be cut off) is fitted by a circle, and points farther
    than three robust deviations are dropped twice before the last fit.

    Args:
        grey: float ``(H, W)`` grey levels (0-255), e.g. the mean of a recording's frames.

    Returns:
        :class:`MirrorFit`; the radius includes the half pixel between the outline's pixel
        centres and the edge.

    Raises:
        ImportBagError: no bright disc with an outline of at least 20 points.
    """
    import scipy.ndimage as ndi

    g = ndi.gaussian_filter(np.asarray(grey, dtype=np.float64), 1.0)
    mask = ndi.binary_opening(g > _otsu(g), iterations=2)
    mask = ndi.binary_fill_holes(mask)
    labels, n = ndi.label(mask)
    if n == 0:
        raise ImportBagError("no bright mirror disc in the frames (all of one brightness)")
    sizes = np.bincount(labels.ravel())[1:]
    disc = labels == int(np.argmax(sizes)) + 1
    edge = disc & ~ndi.binary_erosion(disc)
    edge[0, :] = edge[-1, :] = edge[:, 0] = edge[:, -1] = False
    v, u = np.nonzero(edge)
    if u.size < 20:
        raise ImportBagError(
            f"the mirror's rim is not visible: {u.size} outline points off the image border"
        )
    u, v = u.astype(np.float64), v.astype(np.float64)
    for _ in range(3):
        u0, v0, r = _circle(u, v)
        res = np.hypot(u - u0, v - v0) - r
        mad = float(np.median(np.abs(res - np.median(res)))) * 1.4826
        keep = np.abs(res) <= max(3.0 * mad, 1.0)
        if keep.sum() < 20:
            break
        u, v = u[keep], v[keep]
    u0, v0, r = _circle(u, v)
    rms = float(np.sqrt(np.mean((np.hypot(u - u0, v - v0) - r) ** 2)))
    return MirrorFit((u0, v0), r + 0.5, rms, int(u.size))


def estimate_mirror(
    bag: str | os.PathLike,
    image_topic: str,
    *,
    frames: int = 20,
    typestore: str = "ros2_humble",
) -> dict[str, Any]:
    """Estimate a recording's mirror centre and radius (``anticipation calibrate-mirror``).

    Reads ``frames`` images spread evenly over the recording, one at a time, averages their
    grey levels and fits the rim (:func:`fit_mirror_rim`).

    Args:
        bag: ROS 1 ``.bag`` file or ROS 2 bag directory.
        image_topic: the camera topic.
        frames: how many images to average (the robot moving makes the disc's content vary,
            the rim stays), default 20.
        typestore: the type store for bags without type definitions (see ``import-bag``).

    Returns:
        The calibration file's contents: ``image_size``, ``center_px``, ``mirror_radius_px``
        and an ``estimate`` entry (``rms_px``, ``rim_points``, ``frames``).
    """
    from anticipation.explore._bag_read import image_connections, iter_images, open_bag

    reader = open_bag(bag, typestore)
    try:
        conns = image_connections(reader, bag, image_topic)
        total = sum(c.msgcount for c in conns)
        if total == 0:
            raise ImportBagError(f"{bag}: topic {image_topic!r} has no messages")
        wanted = set(np.unique(np.linspace(0, total - 1, max(1, min(frames, total))).round()))
        acc, shape, used = None, None, 0
        for _index, rgb, _grey in iter_images(reader, conns, image_topic, wanted):
            if shape is None:
                shape = rgb.shape
                acc = np.zeros(shape[:2], np.float64)
            elif rgb.shape != shape:
                raise ImportBagError(
                    f"{bag}: topic {image_topic!r} changes its image size ({shape} then "
                    f"{rgb.shape}); calibrate each camera setting apart"
                )
            acc += rgb.astype(np.float64).mean(axis=2)
            used += 1
    finally:
        reader.close()
    fit = fit_mirror_rim(acc / used)
    return {
        "image_size": [int(shape[0]), int(shape[1])],
        "center_px": [round(fit.center_px[0], 2), round(fit.center_px[1], 2)],
        "mirror_radius_px": round(fit.radius_px, 2),
        "estimate": {
            "bag": str(Path(bag).resolve()),
            "image_topic": image_topic,
            "frames": used,
            "rms_px": round(fit.rms_px, 3),
            "rim_points": fit.n_points,
        },
    }
