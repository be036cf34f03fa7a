"""P1's retina: the 40 x 40 red-contrast image of the omnidirectional camera (P1 §3.2).

The processing of P1 §3.2, step by step (:meth:`Retina.process`):

1. grey value per pixel ``g = R - (G + B) / 2`` (0-255 scale; negative values, i.e. green or
   blue, are clipped to 0 as in an 8-bit grey image);
2. radial transform about the image centre: a pixel at distance ``r`` from the centre moves to
   distance ``R = R_edge * (r / r_max) ** exponent`` with ``exponent = 2`` ("the new distance of
   a pixel to the image center was proportional to the square of the original distance"),
   ``R_edge`` being half the output size and ``r_max`` the camera radius that reaches the
   retina's edge (the *radial range*); sampled bilinearly on a grid ``supersample`` times finer
   than the output;
3. blur (Gaussian, ``blur_sigma`` output pixels) and subsample to ``size x size`` (block mean);
4. scale to [0, 1] with 0 = white (no red) and 1 = black (obstacle): ``clip(g / gray_black)``.

Steps 1-2 are one precomputed sparse linear map, so a frame costs well under a millisecond.

The image keeps the camera's orientation: the robot's forward direction points up (row 0) and
the image is mirror reversed, the robot's left on the image's right. :attr:`Retina.robot_center`
is where the floor point under the robot's rotation axis lands (P1 §2: "within each image, the
center of the robot is identified"; P1 Fig. 9, 12 draw it as a small circle).

P1 §4.2 (Fig. 12) measures, from that centre, the distance to the nearest obstacle pixel in three
36° sectors in front of the robot: :func:`frontal_sectors` (one image) and
:func:`frontal_sectors_batch` (numpy or torch, ``(B, H, W)``), precomputing each pixel's sector
and distance once per geometry. They return ``(left, front, right)`` *from the robot's point of
view*: the robot's left sector is the image sector to the right of "up".
"""

from __future__ import annotations

import functools
import math

import numpy as np
import scipy.ndimage as ndi
import scipy.sparse as sp

from anticipation.camera import OmniGeometry
from anticipation.errors import ConfigError

__all__ = [
    "Retina",
    "frontal_sectors",
    "frontal_sectors_batch",
    "red_contrast",
    "RETINA_MAX_VIEW_DEG",
]

RETINA_MAX_VIEW_DEG = 72.0
"""Ray angle from straight down (deg) whose image radius is the default radial range ``r_max``.

Calibrated (chosen) so that with the default camera a brick 85 cm in front of the robot lies
about 18.5 retina px from the robot's centre and free floor beyond about 1 m reads 20 px or
more (see :mod:`anticipation.calibration`)."""

FRONTAL_SECTOR_DEG = 36.0
"""Width of each of P1's three frontal sectors (deg), P1 §4.2."""


def red_contrast(rgb: np.ndarray) -> np.ndarray:
    """``R - (G + B) / 2`` of an RGB image ``(..., 3)`` as float32 (0-255 scale, may be < 0)."""
    x = np.asarray(rgb, dtype=np.float32)
    return x[..., 0] - 0.5 * (x[..., 1] + x[..., 2])


def _number(name, value, low, high, unit, closed_low=True):
    ok = (
        not isinstance(value, bool)
        and isinstance(value, int | float)
        and math.isfinite(value)
        and (value >= low if closed_low else value > low)
        and value <= high
    )
    if not ok:
        lb = "[" if closed_low else "("
        raise ConfigError(
            f"Retina: parameter {name!r} = {value!r} is out of range; "
            f"allowed: a number in {lb}{low:g}, {high:g}] {unit}"
        )
    return float(value)


def _pair(name, value, default, kind):
    """A validated pair of finite numbers (``kind`` int: positive ints), or ``default``."""
    if value is None:
        return tuple(kind(v) for v in default)
    try:
        a, b = value
        ok = all(
            not isinstance(v, bool)
            and isinstance(v, int | float | np.integer | np.floating)
            and math.isfinite(v)
            and (kind is float or (float(v) == int(v) and v >= 1))
            for v in (a, b)
        )
    except (TypeError, ValueError):
        ok = False
    if not ok:
        what = "two ints >= 1 (px)" if kind is int else "two finite numbers (px)"
        raise ConfigError(f"parameter {name!r} = {value!r}; allowed: {what}")
    return (kind(a), kind(b))


class Retina:
    """P1's 40 x 40 retina computed from omnidirectional RGB images (P1 §3.2).

    Args:
        camera: the camera whose images are processed; its image size, centre and robot centre
            are used. Default: ``OmniGeometry()`` (the simulated rig's geometry).
        size: output width = height (retina pixels), default 40 (P1 §3.2).
        exponent: the radial law's exponent, default 2 (P1 §3.2: new radius proportional to
            the square of the old).
        max_radius_px: radial range ``r_max``: the camera-image radius (px) mapped to the
            retina's edge (``size / 2`` from its centre). Default: the camera's radius at
            :data:`RETINA_MAX_VIEW_DEG` (about 65.6 px for the default camera; calibrated).
        blur_sigma: Gaussian blur before subsampling, in output pixels, default 0.5 (chosen).
        supersample: samples per output pixel and axis for the transform, default 4 (chosen).
        gray_black: red contrast (0-255 scale) that maps to 1 (black), default 70 (chosen: the
            default camera's brick faces read 66-146 depending on their shading, so that bricks
            come out black as in P1's figures; floor, walls and the robot read about 0).
        image_size: ``(height, width)`` of the input images (px); default the camera's. With
            ``center_px`` and ``robot_center_px`` this describes another camera's images (e.g.
            a real robot's frames) without an :class:`~anticipation.camera.OmniGeometry`.
        center_px: ``(u, v)`` of the mirror axis in the input images; default the camera's.
        robot_center_px: ``(u, v)`` of the robot's centre in the input images; default the
            camera's :attr:`~anticipation.camera.OmniGeometry.robot_center_px`.

    Attributes:
        robot_center: ``(row, col)`` of the robot's centre in retina pixel-index coordinates.
    """

    def __init__(
        self,
        camera: OmniGeometry | None = None,
        *,
        size: int = 40,
        exponent: float = 2.0,
        max_radius_px: float | None = None,
        blur_sigma: float = 0.5,
        supersample: int = 4,
        gray_black: float = 70.0,
        image_size: tuple[int, int] | None = None,
        center_px: tuple[float, float] | None = None,
        robot_center_px: tuple[float, float] | None = None,
    ) -> None:
        self.camera = OmniGeometry() if camera is None else camera
        self.image_size = _pair("image_size", image_size, self.camera.image_size, int)
        self.center_px = _pair("center_px", center_px, self.camera.center_px, float)
        self.robot_center_px = _pair(
            "robot_center_px", robot_center_px, self.camera.robot_center_px, float
        )
        if isinstance(size, bool) or not isinstance(size, int) or not 4 <= size <= 1024:
            raise ConfigError(f"Retina: parameter 'size' = {size!r}; allowed: an int in [4, 1024]")
        if isinstance(supersample, bool) or not isinstance(supersample, int):
            raise ConfigError(
                f"Retina: parameter 'supersample' = {supersample!r}; allowed: an int in [1, 16]"
            )
        if not 1 <= supersample <= 16:
            raise ConfigError(
                f"Retina: parameter 'supersample' = {supersample!r}; allowed: an int in [1, 16]"
            )
        self.size = size
        self.exponent = _number("exponent", exponent, 0.0, 10.0, "", closed_low=False)
        if max_radius_px is None:
            max_radius_px = float(self.camera.radius_px(math.radians(RETINA_MAX_VIEW_DEG)))
        self.max_radius_px = _number("max_radius_px", max_radius_px, 0.0, 1e5, "px", False)
        self.blur_sigma = _number("blur_sigma", blur_sigma, 0.0, 10.0, "output px")
        self.supersample = supersample
        self.gray_black = _number("gray_black", gray_black, 0.0, 1e4, "grey levels", False)
        self._build()

    # ---------------------------------------------------------------- geometry

    def to_retina(self, uv: np.ndarray) -> np.ndarray:
        """Map camera pixel coordinates ``(N, 2)`` ``(u, v)`` to retina ``(N, 2)`` ``(row, col)``.

        The forward radial law ``R = R_edge * (r / r_max) ** exponent`` about the image centre.
        """
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        u0, v0 = self.center_px
        du, dv = uv[:, 0] - u0, uv[:, 1] - v0
        r = np.hypot(du, dv)
        big_r = (self.size / 2.0) * (r / self.max_radius_px) ** self.exponent
        with np.errstate(invalid="ignore", divide="ignore"):
            scale = np.where(r > 0, big_r / r, 0.0)
        c = (self.size - 1) / 2.0
        return np.stack([c + dv * scale, c + du * scale], axis=1)

    def from_retina(self, rc: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`to_retina`: retina ``(row, col)`` ``(N, 2)`` to camera ``(u, v)``."""
        rc = np.asarray(rc, dtype=float).reshape(-1, 2)
        c = (self.size - 1) / 2.0
        dr, dc = rc[:, 0] - c, rc[:, 1] - c
        big_r = np.hypot(dr, dc)
        r = self.max_radius_px * (big_r / (self.size / 2.0)) ** (1.0 / self.exponent)
        with np.errstate(invalid="ignore", divide="ignore"):
            scale = np.where(big_r > 0, r / big_r, 0.0)
        u0, v0 = self.center_px
        return np.stack([u0 + dc * scale, v0 + dr * scale], axis=1)

    @property
    def robot_center(self) -> tuple[float, float]:
        """``(row, col)`` of the robot's centre (floor under the rotation axis) in the retina."""
        rc = self.to_retina(np.array([self.robot_center_px]))[0]
        return (float(rc[0]), float(rc[1]))

    def _build(self) -> None:
        n, s = self.size, self.supersample
        h, w = self.image_size
        fine = n * s
        k = (np.arange(fine) + 0.5) / s - 0.5  # retina index coordinate of each sub-sample
        rr, cc = np.meshgrid(k, k, indexing="ij")
        uv = self.from_retina(np.stack([rr.ravel(), cc.ravel()], axis=1))
        u, v = uv[:, 0], uv[:, 1]
        u_f, v_f = np.floor(u), np.floor(v)
        fu, fv = u - u_f, v - v_f
        rows, cols, vals = [], [], []
        idx = np.arange(fine * fine)
        corners = [
            (0, 0, (1 - fu) * (1 - fv)),
            (1, 0, fu * (1 - fv)),
            (0, 1, (1 - fu) * fv),
            (1, 1, fu * fv),
        ]
        for du, dv, wt in corners:
            uu, vv = u_f.astype(np.int64) + du, v_f.astype(np.int64) + dv
            ok = (uu >= 0) & (uu < w) & (vv >= 0) & (vv < h) & (wt > 0)
            rows.append(idx[ok])
            cols.append(vv[ok] * w + uu[ok])
            vals.append(wt[ok])
        self._transform = sp.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(fine * fine, h * w),
            dtype=np.float32,
        )

    # ---------------------------------------------------------------- processing

    def process(self, rgb: np.ndarray) -> np.ndarray:
        """The retina image of one camera frame.

        Args:
            rgb: uint8 (or float, 0-255) ``(H, W, 3)`` image, ``(H, W) = image_size``.

        Returns:
            float32 ``(size, size)`` in [0, 1], 1 = obstacle (red).
        """
        rgb = np.asarray(rgb)
        if rgb.shape != (*self.image_size, 3):
            raise ConfigError(
                f"Retina.process: image shape {rgb.shape}; allowed: "
                f"{(*self.image_size, 3)} (the image size this retina was built for, RGB)"
            )
        g = np.maximum(red_contrast(rgb), 0.0).ravel()
        fine_n = self.size * self.supersample
        fine = (self._transform @ g).reshape(fine_n, fine_n)
        if self.blur_sigma > 0:
            fine = ndi.gaussian_filter(fine, self.blur_sigma * self.supersample, mode="constant")
        s = self.supersample
        out = fine.reshape(self.size, s, self.size, s).mean(axis=(1, 3))
        return np.clip(out / self.gray_black, 0.0, 1.0).astype(np.float32)

    def frontal_sectors(self, image, center=None, threshold: float = 0.5):
        """:func:`frontal_sectors` with the retina's :attr:`robot_center` as default centre."""
        return frontal_sectors(image, self.robot_center if center is None else center, threshold)

    def frontal_sectors_batch(self, images, center=None, threshold: float = 0.5):
        """:func:`frontal_sectors_batch` with :attr:`robot_center` as default centre."""
        c = self.robot_center if center is None else center
        return frontal_sectors_batch(images, c, threshold)


# -------------------------------------------------------------------- frontal sectors


@functools.lru_cache(maxsize=32)
def _frontal_geometry(h: int, w: int, row: float, col: float):
    """Pixels of the three frontal sectors, with their distances (px), for a centre.

    Returns:
        ``(idx, dist, far)``: flat pixel indices ``(M,)`` of the three sectors' pixels ordered
        left, front, right; their distances ``(M,)`` from the centre; ``bounds (4,)`` such that
        sector ``k`` is ``idx[bounds[k]:bounds[k + 1]]``; and ``far (3,)``, each sector's
        farthest pixel distance.
    """
    rr, cc = np.mgrid[0:h, 0:w].astype(float)
    fwd = row - rr  # image up = robot forward
    left = cc - col  # image right = robot left (mirror reversed)
    dist = np.hypot(fwd, left).ravel()
    bearing = np.degrees(np.arctan2(left, fwd)).ravel()  # + = robot's left
    half = FRONTAL_SECTOR_DEG / 2
    members = [
        np.flatnonzero((bearing >= half) & (bearing < 3 * half)),  # left
        np.flatnonzero((bearing >= -half) & (bearing < half)),  # front
        np.flatnonzero((bearing >= -3 * half) & (bearing < -half)),  # right
    ]
    if any(m.size == 0 for m in members):
        raise ConfigError(
            f"frontal_sectors: center = ({row:g}, {col:g}) leaves a sector without pixels in "
            f"a {h} x {w} image; allowed: a centre inside the image"
        )
    idx = np.concatenate(members)
    bounds = np.cumsum([0] + [m.size for m in members])
    far = np.array([dist[m].max() if m.size else 0.0 for m in members])
    d = dist[idx]
    for arr in (idx, d, bounds, far):
        arr.setflags(write=False)
    return idx, d, bounds, far


@functools.lru_cache(maxsize=32)
def _torch_geometry(h: int, w: int, row: float, col: float, device: str):
    """:func:`_frontal_geometry` as torch tensors on ``device`` (cached)."""
    import torch

    idx, d, bounds, far = _frontal_geometry(h, w, row, col)
    return (
        torch.tensor(np.array(idx), dtype=torch.long, device=device),
        torch.tensor(np.array(d), dtype=torch.float32, device=device),
        bounds,
        torch.tensor(np.array(far), dtype=torch.float32, device=device),
    )


def _check_center(center, h, w):
    try:
        row, col = (float(center[0]), float(center[1]))
    except (TypeError, IndexError, ValueError) as exc:
        raise ConfigError(
            f"frontal_sectors: center = {center!r}; allowed: (row, col) numbers"
        ) from exc
    if not (math.isfinite(row) and math.isfinite(col)):
        raise ConfigError(f"frontal_sectors: center = {center!r}; allowed: finite (row, col)")
    return round(row, 9), round(col, 9)


def frontal_sectors(image, center, threshold: float = 0.5) -> np.ndarray:
    """Distances to the nearest obstacle in P1's three frontal 36° sectors (P1 §4.2, Fig. 12).

    Args:
        image: ``(H, W)`` retina image in [0, 1] (numpy or torch), 1 = obstacle.
        center: ``(row, col)`` of the robot's centre (e.g. :attr:`Retina.robot_center`).
        threshold: a pixel counts as obstacle when its value is ``>= threshold``, default 0.5.

    Returns:
        float64 ``(3,)``: ``(left, front, right)`` from the robot's point of view, each the
        Euclidean distance (retina px) from ``center`` to the nearest obstacle pixel centre in
        that sector; a sector without obstacle reports its farthest pixel (free as far as the
        image reaches). The front sector spans bearings -18°..18°, left 18°..54° (image right
        of up: the image is mirror reversed), right -54°..-18°.
    """
    arr = np.asarray(image.detach().cpu().numpy() if hasattr(image, "detach") else image)
    if arr.ndim != 2:
        raise ConfigError(f"frontal_sectors: image shape {arr.shape}; allowed: (H, W)")
    return frontal_sectors_batch(arr[None], center, threshold)[0]


def frontal_sectors_batch(images, center, threshold: float = 0.5):
    """Batched :func:`frontal_sectors`.

    Args:
        images: ``(B, H, W)`` numpy array or torch tensor in [0, 1].
        center: ``(row, col)`` of the robot's centre.
        threshold: obstacle threshold, default 0.5.

    Returns:
        ``(B, 3)`` distances ``(left, front, right)`` (retina px): float64 numpy for numpy
        input, a float32 tensor on the input's device for torch input.
    """
    is_torch = hasattr(images, "detach")
    shape = tuple(images.shape)
    if len(shape) != 3:
        raise ConfigError(f"frontal_sectors_batch: images shape {shape}; allowed: (B, H, W)")
    b, h, w = shape
    row, col = _check_center(center, h, w)
    if is_torch:
        import torch

        idx, d, bounds, far = _torch_geometry(h, w, row, col, str(images.device))
        vals = images.reshape(b, h * w)[:, idx] >= threshold
        masked = torch.where(vals, d[None], torch.full_like(d[None], float("inf")))
        out = torch.stack(
            [masked[:, bounds[k] : bounds[k + 1]].amin(dim=1) for k in range(3)], dim=1
        )
        return torch.where(torch.isinf(out), far[None].expand_as(out), out)
    idx, d, bounds, far = _frontal_geometry(h, w, row, col)
    vals = np.asarray(images).reshape(b, h * w)[:, idx] >= threshold
    masked = np.where(vals, d[None], np.inf)
    out = np.minimum.reduceat(masked, bounds[:3], axis=1)
    return np.where(np.isinf(out), far[None], out)
