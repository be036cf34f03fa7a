"""P3's visual feature cells: the centre of the largest green blob (P3 §II-A).

The feature of interest ``v_f = (x, y)`` is the centre of the largest connected region of
"green" pixels in normalised image coordinates: ``x = (column + 0.5) / W``, ``y = (row + 0.5) /
H``, both in [0, 1] with (0.5, 0.5) the image centre; ``(-1, -1)`` when nothing is seen (P3
Fig. 7). Connected regions come from :func:`scipy.ndimage.label` (4-connectivity).

A pixel is green when, with channels in [0, 1], ``g >= min_green``, ``g - r >= margin`` and
``g - b >= margin``: a chromaticity test that does not depend on the rest of the scene.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from anticipation.errors import ConfigError

NOT_SEEN = np.array([-1.0, -1.0])
"""The feature value when no blob is seen (P3 Fig. 7)."""


def green_mask(rgb: np.ndarray, min_green: float = 0.3, margin: float = 0.15) -> np.ndarray:
    """Boolean mask ``(H, W)`` of the green pixels of an ``(H, W, 3)`` image (uint8 or float)."""
    img = np.asarray(rgb)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ConfigError(f"green_mask: field 'rgb' has shape {img.shape}; expected (H, W, 3)")
    if img.dtype == np.uint8:
        img = img.astype(np.float32) / 255.0
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (g >= min_green) & (g - r >= margin) & (g - b >= margin)


def largest_blob_center(
    rgb: np.ndarray, min_pixels: int = 3, min_green: float = 0.3, margin: float = 0.15
) -> np.ndarray:
    """Centre of the largest green blob in normalised image coordinates.

    Args:
        rgb: image ``(H, W, 3)``, uint8 or float in [0, 1].
        min_pixels: blobs smaller than this count as nothing seen (noise), default 3.
        min_green: minimum green channel value, default 0.3.
        margin: minimum excess of green over red and over blue, default 0.15.

    Returns:
        ``(2,)`` float ``(x, y)`` in [0, 1], or ``(-1, -1)`` when no blob is seen.
    """
    mask = green_mask(rgb, min_green, margin)
    labels, n = ndimage.label(mask)
    if n == 0:
        return NOT_SEEN.copy()
    sizes = np.bincount(labels.ravel())[1:]
    k = int(np.argmax(sizes)) + 1
    if sizes[k - 1] < min_pixels:
        return NOT_SEEN.copy()
    row, col = ndimage.center_of_mass(mask, labels, k)
    h, w = mask.shape
    return np.array([(col + 0.5) / w, (row + 0.5) / h])


def is_seen(v_f: np.ndarray) -> bool:
    """Whether a feature value is a real observation (not the ``(-1, -1)`` marker)."""
    return bool(np.all(np.asarray(v_f) >= 0.0))
