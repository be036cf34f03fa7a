"""P2's sensory representation: distances to the nearest red obstacle in 10 sectors (P2 §2.4).

P2 §2.4, step by step (:meth:`SectorSensor.process`):

1. red contrast ``g = R - (G + B) / 2`` per pixel of the camera image (0-255 scale);
2. smoothing with a binomial filter (separable, ``binomial_order`` + 1 taps, default 3:
   ``[1, 2, 1] / 4`` per axis);
3. threshold: a pixel is obstacle when the smoothed contrast is ``> threshold``;
4. in 10 sectors of 36° around the robot's centre (the image of the floor point under the
   rotation axis, :attr:`SectorSensor.robot_center`), the Euclidean distance in camera pixels
   from that centre to the closest obstacle pixel.

Sector numbering (chosen to match P2 §3.2, which calls sector 4 the "back right" one): sector
``k`` is centred on the robot-frame bearing ``-36° * k``, i.e. sector 0 is the front (bearings
-18°..18°) and the numbers run clockwise seen from above: 1 (-36°) and 2 (-72°) front right, 3
(-108°) and 4 (-144°) back right, 5 the back (180°), 6-9 on the left (144° ... 36°); straight
right (-90°) is the border of sectors 2 and 3. In the (mirror-reversed) image, the robot's right
is the image's left.
A sector in which no pixel passes the threshold reports its farthest visible pixel (free as far
as the mirror sees). Distances are in the pixels of the camera image. Pixels the robot's body
hides (P2 §2.3: the bottom of obstacles close behind the robot) simply show no red.

P2's camera (:func:`p2_geometry` here; the simulated camera that renders with it is
:func:`anticipation.world.omnicam.p2_camera`, used by every P2 protocol, experiment and command):
the default :class:`~anticipation.camera.OmniGeometry` (P1's, whose calibration and retina
thresholds depend on it) with the viewpoint raised to :data:`P2_CAMERA_PARAMS` ``height_m`` = 0.70 m
and the focal length ``focal_px`` = 210 px. Why (measured with the world's ground truth, noise off,
1 500 random collision-free poses in the circle; checked in ``tests/sensing/test_sectors.py``): with
the default camera (viewpoint 0.40 m, 150 px) the back sectors never exceed 58.8-60 px (sectors 4-6;
64-65 px in sectors 3 and 7: the robot's centre lies 12.7 px behind the image centre, so a brick
straight behind at the farthest reachable 1.6 m reads 71 - 12.7 px), so P2 §3.2's goals up to 65 px,
which "it was physically possible for each sector to attain", were out of reach for about 12 % of
uniform goal draws (16 % counting only poses at least 5 cm from a brick); and the body (deck 0.25 m,
wheels 0.215 m high) hid the bottom of bricks up to 0.3 m beside the robot, so the side sectors
stayed at 44.5 px from 0.3 m down to 0.1 m and a too-close rule on sector values could not see a
brick beside the robot. With P2's camera every sector attains every value of [50, 65] px (to 0.5 px)
at poses where no sector is below the P2 protocols' too-close thresholds
(:class:`~anticipation.explore.p2_protocols.P2TrainExploration`), the largest there being 67-68 px
in the back sectors 4-6 (straight behind: 67 px with the front 0.2 m from a brick), the robot at the
circle's centre reads 55-66 px, the brick ring spans about 110-160 px in diameter (P2 §4: "about 140
pixels"), and the front and side sectors fall monotonically down to contact (front 50 px at 0.3 m,
35 px at 0.1 m; side 44.5 px at 0.3 m, 31 px at 0.1 m); only straight behind do the bricks' bottoms
stay hidden closer than 0.15 m (34 px), as P2 §2.3 reports for its robot.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.ndimage as ndi
from scipy.special import comb

from anticipation.camera import P2_CAMERA_PARAMS, OmniGeometry
from anticipation.errors import ConfigError
from anticipation.sensing.retina import _pair, red_contrast

__all__ = [
    "SectorSensor",
    "N_SECTORS",
    "P2_CAMERA_PARAMS",
    "p2_geometry",
    "p2_sensor",
]

N_SECTORS = 10
"""Number of sectors (P2 §2.4)."""

SECTOR_DEG = 360.0 / N_SECTORS
"""Angular width of one sector (deg): 36."""


def p2_geometry(**overrides: Any) -> OmniGeometry:
    """P2's camera geometry: ``OmniGeometry(**P2_CAMERA_PARAMS, **overrides)``."""
    return OmniGeometry(**(P2_CAMERA_PARAMS | overrides))


def p2_sensor(camera: OmniGeometry | None = None) -> SectorSensor:
    """P2's sector sensor on ``camera`` (default :func:`p2_geometry`)."""
    return SectorSensor(p2_geometry() if camera is None else camera)


def binomial_kernel(order: int) -> np.ndarray:
    """Normalised binomial filter taps ``C(order, k) / 2**order``, ``k = 0..order``."""
    return np.array([comb(order, k, exact=True) for k in range(order + 1)], float) / 2.0**order


class SectorSensor:
    """Distances (camera px) to the nearest red obstacle in 10 sectors of 36° (P2 §2.4).

    Args:
        camera: the geometry of the camera whose images are processed. Default:
            ``OmniGeometry()``.
        threshold: smoothed red contrast (0-255 scale) above which a pixel is obstacle,
            default 50 (chosen: lit red bricks read 80-140, floor, walls and body about 0).
        binomial_order: order of the binomial smoothing filter, default 2 (3 taps; chosen,
            P2 names no size); 0 disables smoothing.
        image_size: ``(height, width)`` of the input images (px); default the camera's.
        robot_center_px: ``(u, v)`` of the robot's centre in the input images; default the
            camera's :attr:`~anticipation.camera.OmniGeometry.robot_center_px`. With
            ``image_size`` this describes another camera's frames.
        visible: boolean ``(H, W)``, the pixels that see the world (a sector's "farthest
            visible pixel" is taken among them); default the camera's mirror disc, or every
            pixel when ``image_size`` differs from the camera's.

    Attributes:
        robot_center: ``(row, col)`` of the robot's centre in the camera image (pixel-index
            coordinates).
    """

    def __init__(
        self,
        camera: OmniGeometry | None = None,
        *,
        threshold: float = 50.0,
        binomial_order: int = 2,
        image_size: tuple[int, int] | None = None,
        robot_center_px: tuple[float, float] | None = None,
        visible: np.ndarray | None = None,
    ) -> None:
        self.camera = OmniGeometry() if camera is None else camera
        self.image_size = _pair("image_size", image_size, self.camera.image_size, int)
        self.robot_center_px = _pair(
            "robot_center_px", robot_center_px, self.camera.robot_center_px, float
        )
        if visible is None:
            same = self.image_size == tuple(self.camera.image_size)
            visible = self.camera.visible_mask() if same else np.ones(self.image_size, bool)
        visible = np.asarray(visible)
        if visible.shape != self.image_size or visible.dtype != bool:
            raise ConfigError(
                f"SectorSensor: parameter 'visible' has {visible.dtype} {visible.shape}; "
                f"allowed: a bool array of shape {self.image_size}"
            )
        self._visible = visible
        if (
            isinstance(threshold, bool)
            or not isinstance(threshold, int | float)
            or not math.isfinite(threshold)
            or not 0.0 <= threshold < 255.0
        ):
            raise ConfigError(
                f"SectorSensor: parameter 'threshold' = {threshold!r}; allowed: a number in "
                "[0, 255) (red contrast, grey levels)"
            )
        if (
            isinstance(binomial_order, bool)
            or not isinstance(binomial_order, int)
            or not 0 <= binomial_order <= 16
        ):
            raise ConfigError(
                f"SectorSensor: parameter 'binomial_order' = {binomial_order!r}; allowed: an "
                "int in [0, 16]"
            )
        self.threshold = float(threshold)
        self.binomial_order = binomial_order
        self._kernel = binomial_kernel(binomial_order)
        self._build()

    @property
    def robot_center(self) -> tuple[float, float]:
        """``(row, col)`` of the robot's centre in the camera image."""
        u, v = self.robot_center_px
        return (v, u)

    @staticmethod
    def sector_bearings_deg() -> np.ndarray:
        """Centre bearing of each sector (deg, robot frame, + = left): ``0, -36, ..., -324``."""
        return -SECTOR_DEG * np.arange(N_SECTORS)

    def _build(self) -> None:
        h, w = self.image_size
        row, col = self.robot_center
        rr, cc = np.mgrid[0:h, 0:w].astype(float)
        fwd, left = row - rr, cc - col  # image up = forward, image right = robot's left
        dist = np.hypot(fwd, left)
        bearing = np.degrees(np.arctan2(left, fwd))  # + = left
        # sector k covers clockwise bearings  -36k - 18 .. -36k + 18
        cw = np.mod(-bearing + SECTOR_DEG / 2, 360.0)
        sector = np.minimum((cw // SECTOR_DEG).astype(np.int64), N_SECTORS - 1)
        flat = np.flatnonzero(self._visible.ravel())
        sec = sector.ravel()[flat]
        order = np.argsort(sec, kind="stable")
        self._pix = flat[order]
        self._dist = dist.ravel()[self._pix]
        counts = np.bincount(sec, minlength=N_SECTORS)
        if (counts == 0).any():
            raise ConfigError("SectorSensor: the camera image leaves a sector without pixels")
        self._starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        self._far = np.maximum.reduceat(self._dist, self._starts)
        self.sector_of_pixel = np.full(h * w, -1, dtype=np.int64)
        self.sector_of_pixel[flat] = sec
        self.sector_of_pixel = self.sector_of_pixel.reshape(h, w)

    def obstacle_mask(self, rgb: np.ndarray) -> np.ndarray:
        """Steps 1-3: boolean ``(H, W)``, ``True`` where the smoothed red contrast passes."""
        rgb = np.asarray(rgb)
        if rgb.shape != (*self.image_size, 3):
            raise ConfigError(
                f"SectorSensor.process: image shape {rgb.shape}; allowed: "
                f"{(*self.image_size, 3)} (the image size this sensor was built for, RGB)"
            )
        g = red_contrast(rgb)
        if self.binomial_order > 0:
            g = ndi.convolve1d(g, self._kernel, axis=0, mode="nearest")
            g = ndi.convolve1d(g, self._kernel, axis=1, mode="nearest")
        return g > self.threshold

    def process(self, rgb: np.ndarray) -> np.ndarray:
        """The 10 sector distances of one camera frame.

        Args:
            rgb: uint8 (or float 0-255) ``(H, W, 3)`` image of :attr:`camera`.

        Returns:
            float32 ``(10,)``: distance (camera px) from :attr:`robot_center` to the nearest
            obstacle pixel in sectors 0 (front), 1, ..., 9 (clockwise from above).
        """
        mask = self.obstacle_mask(rgb).ravel()[self._pix]
        d = np.where(mask, self._dist, np.inf)
        out = np.minimum.reduceat(d, self._starts)
        return np.where(np.isinf(out), self._far, out).astype(np.float32)
