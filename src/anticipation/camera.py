"""The omnidirectional camera's geometry: what a calibrated catadioptric camera tells its robot.

P1 §3.2 (footnote 2) and P2 §2.1 describe the rig: a hyperbolic mirror above a perspective
camera, the single viewpoint 12 cm in front of the Pioneer's rotation axis. The *unified
projection model* (Geyer & Daniilidis 2000; Mei & Rives 2007) describes it with two numbers, the
mirror parameter ``xi`` and the generalised focal length ``gamma``: a ray at angle ``theta``
from straight down lands at image radius ``r = gamma * sin(theta) / (xi + cos(theta))`` around
the image of the mirror axis. :class:`OmniGeometry` holds that model and what follows from it
(the image size and centre, where the floor under the rotation axis appears, which pixels see
through the mirror) and nothing about a world.

This module is the bottom of the package: perception (``sensing``) reads the camera through it,
as a real robot reads its camera calibration, and the simulated world
(:class:`anticipation.world.omnicam.OmniCamera`) derives from it and adds the rendering. The
derivation of ``xi`` and ``gamma`` from the mirror's shape is in :func:`mirror_parameters`;
:mod:`anticipation.world.omnicam` has the full description of the simulated rig.
"""

from __future__ import annotations

import math

import numpy as np

from anticipation.errors import ConfigError

__all__ = ["OmniGeometry", "P2_CAMERA_PARAMS", "mirror_parameters"]

CAMERA_OFFSET_M = 0.12
"""The viewpoint's default distance in front of the rotation axis (m), P2 §2.1."""

MAX_OFFSET_M = 1.0
"""Largest ``|offset_m|`` the geometry accepts (m); a robot model may allow less."""

P2_CAMERA_PARAMS: dict[str, float] = {"height_m": 0.70, "focal_px": 210.0}
"""P2's camera: the :class:`OmniGeometry` (and ``OmniCamera``) arguments that differ from the
default.

Chosen values (P2 gives neither): the viewpoint 0.70 m above the floor, the mirror on a mast
above the Pioneer's deck as in P2 Fig. 1; the focal length so that every sector can attain P2's
goal values 50-65 px inside the circle (P2 §3.2) with the camera 12 cm in front of the rotation
axis (P2 §2.1, unchanged). The image stays a 240 px crop around the mirror (the disc is about
330 px wide; the crop sees the floor to 8 m, every brick of the circle from every pose)."""


def mirror_parameters(a_mm: float, b_mm: float) -> tuple[float, float]:
    """Unified-model parameters of a hyperbolic mirror ``(z + c)^2/a^2 - rho^2/b^2 = 1``.

    Args:
        a_mm: the hyperbola's semi-axis along the mirror axis (mm).
        b_mm: the semi-axis across it (mm).

    Returns:
        ``(xi, eta)``: the sphere-projection offset ``xi = 2 c / (2 a + 2 p)`` in (0, 1) and the
        factor ``eta = 2 p / (2 a + 2 p)`` with ``gamma = eta * f`` for a camera of focal
        length ``f``, where ``c = sqrt(a^2 + b^2)`` and ``p = b^2 / (2 a)`` (Mei & Rives 2007).

    Example:
        >>> xi, eta = mirror_parameters(21.57, 32.49)
        >>> round(xi, 4), round(eta, 4)
        (0.8471, 0.5315)
    """
    c = math.hypot(a_mm, b_mm)
    p = b_mm * b_mm / (2.0 * a_mm)
    return 2.0 * c / (2.0 * a_mm + 2.0 * p), 2.0 * p / (2.0 * a_mm + 2.0 * p)


class OmniGeometry:
    """A single-viewpoint hyperbolic catadioptric camera's projection, without a world.

    Args:
        image_size: width = height of the images (pixels), default 240.
        mirror_a_mm: hyperbola semi-axis along the mirror axis (mm), default 21.57.
        mirror_b_mm: hyperbola semi-axis across the axis (mm), default 32.49.
        focal_px: focal length of the perspective camera behind the mirror (pixels), default 150.
        height_m: height of the single viewpoint above the floor (m), default 0.40.
        offset_m: viewpoint position in front of the rotation axis (m), default 0.12 (P2 §2.1).
        max_view_deg: largest ray angle from straight down that the mirror reflects (deg),
            default 100; pixels beyond it see nothing.
        lens_view_deg: rays closer than this to straight down see the camera's own lens
            reflected in the mirror (deg), default 18.

    The defaults are the simulated rig's (:class:`anticipation.world.omnicam.OmniCamera`, which
    says how each was chosen); a real robot passes its own calibration.

    Attributes:
        xi: the unified model's mirror parameter (dimensionless, in (0, 1)).
        gamma: the generalised focal length (pixels).
    """

    def __init__(
        self,
        *,
        image_size: int = 240,
        mirror_a_mm: float = 21.57,
        mirror_b_mm: float = 32.49,
        focal_px: float = 150.0,
        height_m: float = 0.40,
        offset_m: float = CAMERA_OFFSET_M,
        max_view_deg: float = 100.0,
        lens_view_deg: float = 18.0,
    ) -> None:
        if isinstance(image_size, bool) or not isinstance(image_size, int) or image_size < 16:
            raise ConfigError(
                f"{self._name}: parameter 'image_size' = {image_size!r}; allowed: an int >= 16 (px)"
            )
        self.image_size_px = image_size
        self.mirror_a_mm = self._check("mirror_a_mm", mirror_a_mm, 1e-3, 1e4, "mm")
        self.mirror_b_mm = self._check("mirror_b_mm", mirror_b_mm, 1e-3, 1e4, "mm")
        self.focal_px = self._check("focal_px", focal_px, 1.0, 1e5, "px")
        self.height_m = self._check("height_m", height_m, 0.05, 3.0, "m")
        self.offset_m = self._check("offset_m", offset_m, *self._offset_range(), "m")
        self.xi, eta = mirror_parameters(self.mirror_a_mm, self.mirror_b_mm)
        self.gamma = eta * self.focal_px
        # rays from the inner focus reach the hyperbola's sheet only below its asymptote,
        # cos(theta) > -1/e (polar form of a conic about its focus)
        ecc = math.hypot(self.mirror_a_mm, self.mirror_b_mm) / self.mirror_a_mm
        horizon_limit = math.degrees(math.acos(-1.0 / ecc)) - 1.0
        self.max_view_deg = self._check("max_view_deg", max_view_deg, 10.0, horizon_limit, "deg")
        self.lens_view_deg = self._check(
            "lens_view_deg", lens_view_deg, 0.0, self.max_view_deg, "deg"
        )
        self._pixel_rays_cache: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    @property
    def _name(self) -> str:
        return type(self).__name__

    def _offset_range(self) -> tuple[float, float]:
        """The allowed ``offset_m`` range (m); a robot model narrows it to its footprint."""
        return (-MAX_OFFSET_M, MAX_OFFSET_M)

    def _check(self, name: str, value, low: float, high: float, unit: str) -> float:
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
        ):
            raise ConfigError(
                f"{self._name}: parameter {name!r} = {value!r} is not a finite number; "
                f"allowed: a number in [{low:g}, {high:g}] {unit}"
            )
        if not low <= value <= high:
            raise ConfigError(
                f"{self._name}: parameter {name!r} = {value!r} is out of range; "
                f"allowed: [{low:g}, {high:g}] {unit}"
            )
        return float(value)

    def geometry_params(self) -> dict:
        """The geometry's constructor arguments and the derived ``xi``, ``gamma`` (metadata)."""
        return {
            "image_size": self.image_size_px,
            "mirror_a_mm": self.mirror_a_mm,
            "mirror_b_mm": self.mirror_b_mm,
            "focal_px": self.focal_px,
            "height_m": self.height_m,
            "offset_m": self.offset_m,
            "max_view_deg": self.max_view_deg,
            "lens_view_deg": self.lens_view_deg,
            "xi": self.xi,
            "gamma_px": self.gamma,
        }

    # ------------------------------------------------------------------ image geometry

    @property
    def image_size(self) -> tuple[int, int]:
        """``(height, width)`` of the images in pixels."""
        return (self.image_size_px, self.image_size_px)

    @property
    def center_px(self) -> tuple[float, float]:
        """The image of the mirror axis ``(u, v)`` = (column, row), in pixel-index coordinates."""
        c = (self.image_size_px - 1) / 2.0
        return (c, c)

    def radius_px(self, theta_rad) -> np.ndarray:
        """Image radius (px) of rays at angle ``theta_rad`` from straight down (array-like)."""
        th = np.asarray(theta_rad, dtype=float)
        return self.gamma * np.sin(th) / (self.xi + np.cos(th))

    def theta_of_radius(self, r_px) -> np.ndarray:
        """Inverse of :meth:`radius_px`: ray angle from straight down (rad) of an image radius."""
        m2 = (np.asarray(r_px, dtype=float) / self.gamma) ** 2
        eta = (self.xi + np.sqrt(1.0 + (1.0 - self.xi**2) * m2)) / (1.0 + m2)
        return np.arccos(np.clip(eta - self.xi, -1.0, 1.0))

    @property
    def robot_center_px(self) -> tuple[float, float]:
        """Image ``(u, v)`` of the floor point under the rotation axis (the robot's centre)."""
        uv = self.project_robot(np.array([[0.0, 0.0, 0.0]]))[0]
        return (float(uv[0]), float(uv[1]))

    def project_robot(self, points_robot: np.ndarray) -> np.ndarray:
        """Project points given in the robot frame into the image.

        Args:
            points_robot: ``(N, 3)`` points (m): x forward from the rotation axis, y to the
                left, z up from the floor.

        Returns:
            float64 ``(N, 2)`` ``(u, v)`` = (column, row) in pixel-index coordinates; ``nan``
            for points the model cannot image (see :meth:`image_of`).
        """
        pts = np.asarray(points_robot, dtype=float).reshape(-1, 3)
        rel = pts - np.array([self.offset_m, 0.0, self.height_m])
        return self.image_of(rel[:, 0], rel[:, 1], rel[:, 2], np.linalg.norm(rel, axis=1))

    def image_of(self, fwd, left, up, dist) -> np.ndarray:
        """Image ``(u, v)`` of directions from the viewpoint, in the robot's axes.

        Args:
            fwd: ``(N,)`` component (m) of the vector from the viewpoint to each point along
                the robot's forward axis.
            left: ``(N,)`` the same along the robot's left axis.
            up: ``(N,)`` the same along the up axis.
            dist: ``(N,)`` the vectors' lengths.

        Returns:
            float64 ``(N, 2)``; the image is mirror reversed (left appears at larger columns)
            and forward points up (row 0); ``nan`` beyond ``arccos(-xi)`` from straight down
            or at the viewpoint itself.
        """
        denom = self.xi * np.asarray(dist) - up
        with np.errstate(divide="ignore", invalid="ignore"):
            ok = denom > 1e-12
            u0, v0 = self.center_px
            u = np.where(ok, u0 + self.gamma * left / denom, np.nan)
            v = np.where(ok, v0 - self.gamma * fwd / denom, np.nan)
        return np.stack([u, v], axis=1)

    def pixel_rays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per pixel: the ray direction and where the mirror lets it through.

        Returns:
            ``(dirs, disc, lens)``: float ``(H, W, 3)`` unit ray directions in the robot's axes
            (forward, left, up) through each pixel centre; bool ``(H, W)`` pixels within
            ``max_view_deg`` of straight down (they see through the mirror); bool ``(H, W)``
            pixels closer than ``lens_view_deg`` (they see the camera's own lens). Computed
            once per camera; callers must not modify the arrays.
        """
        if self._pixel_rays_cache is None:
            n = self.image_size_px
            u0, v0 = self.center_px
            vv, uu = np.mgrid[0:n, 0:n].astype(float)
            mx = (uu - u0) / self.gamma  # robot's left (mirror reversed: left is image right)
            my = (v0 - vv) / self.gamma  # robot's forward (image up)
            m2 = mx**2 + my**2
            eta = (self.xi + np.sqrt(1.0 + (1.0 - self.xi**2) * m2)) / (1.0 + m2)
            fwd, left, down = eta * my, eta * mx, eta - self.xi
            theta = np.degrees(np.arccos(np.clip(down, -1.0, 1.0)))
            disc = theta <= self.max_view_deg
            lens = theta < self.lens_view_deg
            dirs = np.stack([fwd, left, -down], axis=-1)
            self._pixel_rays_cache = (dirs, disc, lens)
        return self._pixel_rays_cache

    def visible_mask(self) -> np.ndarray:
        """Boolean ``(H, W)``: the pixels inside the mirror's disc (they see something)."""
        return self.pixel_rays()[1].copy()
