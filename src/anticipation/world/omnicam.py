"""The omnidirectional camera: a single-viewpoint hyperbolic catadioptric camera, ray cast.

P1 §3.2 (footnote 2) and P2 §2.1 describe the rig: an Accowle hyperbolic mirror ("middle size,
wide view") above a Pentax TS2V314A lens on a DFK 4303/P camera, the camera's optical axis 12 cm
in front of the Pioneer's rotation axis, a circular cover on top of the mirror, images grabbed at
640 x 480 pixels. This module models that rig with the *unified projection model* (Geyer &
Daniilidis 2000; Mei & Rives 2007): a world direction ``X`` seen from the mirror's inner focus
(the single effective viewpoint) is put on the unit sphere, ``Xs = X / |X|``, and projected from
a point at distance ``xi`` behind the sphere's centre,

    m = (Xs_1, Xs_2) / (Xs_3 + xi),        (u, v) = (u0, v0) + gamma * m,

with the sphere axis ``Xs_3`` pointing from the viewpoint straight down to the camera. For a
hyperbolic mirror ``(z + c)^2 / a^2 - rho^2 / b^2 = 1`` (foci ``2 c`` apart, ``c^2 = a^2 + b^2``)
and a perspective camera of focal length ``f`` (pixels) at the outer focus,

    p = b^2 / (2 a),   xi = 2 c / (2 a + 2 p) = 2 e / (1 + e^2),   gamma = f * 2 p / (2 a + 2 p),

``e = c / a`` being the eccentricity (Mei & Rives 2007, table 1; checked against an explicit
reflection off the mirror in ``tests/world/test_omnicam.py``). Written with the angle ``theta``
of a ray from straight down, a direction lands at the image radius
``r = gamma * sin(theta) / (xi + cos(theta))``: the robot's own body near the centre, the floor
farther out, the horizon at ``gamma / xi``.

Image orientation: the robot's forward direction points up in the image (towards row 0) and the
image is *mirror reversed* (P1 §4.2, footnote 3): what lies on the robot's left appears on the
image's right (larger column).

Rendering casts one ray per pixel (directions precomputed once per camera) against, nearest hit
first: the robot's own body and the camera's reflection in the mirror (fixed in the camera frame,
so precomputed too; they hide the image centre and, as in P2 §2.3, the bottom of obstacles close
behind the robot), every brick's oriented box (slab test, each brick only against the pixels of
its projected bounding rectangle), the arena border (a low elliptic wall), the textured grey
floor, and a room beyond (walls and ceiling, none of them red). Bricks get Lambert shading per
face, a colour variation per brick (fixed by the brick's pose, so that it does not flicker
between frames) and a faint paper texture; the sensor adds Gaussian noise from the ``rng`` the
caller passes. Everything is vectorised numpy.

Parameter sources (the class docstring repeats them per argument): mirror ``a, b`` -- the issue's
starting point, a mirror once listed for this rig; viewpoint offset -- P2 §2.1; focal length,
viewpoint height, field of view, body shape, colours and noise -- chosen values, calibrated as
described in :mod:`anticipation.calibration` (P2's goal distances 50-65 px and P1's
pixel thresholds 6-20 px get sensible physical meanings).
"""

from __future__ import annotations

import functools
import math
import zlib
from dataclasses import dataclass

import numpy as np
import scipy.ndimage as ndi

from anticipation.camera import P2_CAMERA_PARAMS, OmniGeometry, mirror_parameters
from anticipation.errors import ConfigError
from anticipation.world.robot import CAMERA_OFFSET, PIONEER_LENGTH, PIONEER_WIDTH
from anticipation.world.scene import Brick, Pose, Scene

__all__ = ["OmniCamera", "BodyBox", "PIONEER_BODY", "mirror_parameters", "p2_camera"]


@dataclass(frozen=True)
class BodyBox:
    """An axis-aligned box of the robot's body in the robot frame (m; x forward, y left, z up).

    Attributes:
        x: ``(min, max)`` along the robot's forward axis, measured from the rotation axis.
        y: ``(min, max)`` to the left.
        z: ``(min, max)`` above the floor.
        rgb: the colour (0-255).
    """

    x: tuple[float, float]
    y: tuple[float, float]
    z: tuple[float, float]
    rgb: tuple[int, int, int]


_HL, _HW = PIONEER_LENGTH / 2, PIONEER_WIDTH / 2
PIONEER_BODY: tuple[BodyBox, ...] = (
    # Deck and chassis (chosen from the Pioneer 2-AT's 0.50 x 0.49 x 0.26 m body; the real robot
    # is red, modelled dark grey so that no self-mask is needed in the red-contrast sensing).
    BodyBox((-0.25, 0.22), (-0.19, 0.19), (0.05, 0.25), (62, 62, 66)),
    # Bumpers out to the 0.626 m footprint (ARIA p2at.p RobotLength), black.
    BodyBox((0.22, _HL), (-0.20, 0.20), (0.07, 0.15), (30, 30, 32)),
    BodyBox((-_HL, -0.25), (-0.20, 0.20), (0.07, 0.15), (30, 30, 32)),
    # Four wheels (0.215 m tyres, 0.095 m wide) out to the 0.505 m width, black rubber.
    BodyBox((0.0275, 0.2425), (_HW - 0.095, _HW), (0.0, 0.215), (26, 26, 26)),
    BodyBox((0.0275, 0.2425), (-_HW, -_HW + 0.095), (0.0, 0.215), (26, 26, 26)),
    BodyBox((-0.2425, -0.0275), (_HW - 0.095, _HW), (0.0, 0.215), (26, 26, 26)),
    BodyBox((-0.2425, -0.0275), (-_HW, -_HW + 0.095), (0.0, 0.215), (26, 26, 26)),
)
"""The Pioneer 2-AT as seen from its camera: chosen boxes inside the 0.626 x 0.505 m footprint."""

_BRICK_RGB = np.array([172.0, 42.0, 36.0], dtype=np.float32)  # red paper (chosen)
_FLOOR_RGB = np.array([128.0, 127.0, 124.0], dtype=np.float32)  # grey floor (chosen)
_BORDER_RGB = np.array([218.0, 218.0, 214.0], dtype=np.float32)  # whitish strip (chosen)
_WALL_RGB = np.array([196.0, 200.0, 206.0], dtype=np.float32)  # off-white walls (chosen)
_SKIRT_RGB = np.array([80.0, 82.0, 90.0], dtype=np.float32)  # skirting board (chosen)
_CEIL_RGB = np.array([225.0, 226.0, 228.0], dtype=np.float32)  # ceiling (chosen)
_LENS_RGB = np.array([28.0, 28.0, 34.0], dtype=np.float32)  # the camera seen in the mirror
_LIGHT = np.array([0.35, 0.25, 1.0]) / np.linalg.norm([0.35, 0.25, 1.0])  # chosen
_AMBIENT, _DIFFUSE = 0.55, 0.45  # chosen
_TEXEL_M = 0.01  # floor texture resolution (m per texel), chosen
_TEXTURE_N = 512  # floor texture period in texels (5.12 m), chosen


def _floor_texture(seed: int) -> np.ndarray:
    """A periodic grey-level texture ``(N, N)`` in [-1, 1]: summed octaves of value noise."""
    rng = np.random.default_rng(seed)
    tex = np.zeros((_TEXTURE_N, _TEXTURE_N))
    for cells, weight in ((8, 0.45), (32, 0.3), (128, 0.15), (512, 0.1)):
        rep = _TEXTURE_N // cells
        coarse = np.kron(rng.uniform(-1.0, 1.0, (cells, cells)), np.ones((rep, rep)))
        if rep > 1:  # smooth the blocks with a periodic box blur of the block size
            coarse = ndi.uniform_filter(coarse, size=rep, mode="wrap")
        tex += weight * coarse
    return (tex / np.abs(tex).max()).astype(np.float32)


@functools.lru_cache(maxsize=4096)
def _brick_tint(brick: Brick) -> np.ndarray:
    """A fixed colour factor per brick (about +-10 % brightness, a little hue), from its pose."""
    key = np.round(np.array([brick.x, brick.y, brick.yaw, *brick.size]), 6).tobytes()
    rng = np.random.default_rng(zlib.crc32(key))
    bright = 1.0 + rng.uniform(-0.10, 0.10)
    hue = rng.uniform(-0.06, 0.06, 3)
    return (bright * (1.0 + hue)).astype(np.float32)


class OmniCamera(OmniGeometry):
    """A single-viewpoint hyperbolic catadioptric camera on the Pioneer, rendered by ray casting.

    The projection is :class:`anticipation.camera.OmniGeometry`'s (what perception may read);
    this class adds the robot's body, the sensor noise and the rendering of a scene.

    Args:
        image_size: width = height of the rendered image (pixels), default 240: a crop around
            the mirror of a frame at P2's pixel scale (chosen; the mirror's image is about
            233 px wide, so P2's sector distances keep their pixel meaning).
        mirror_a_mm: hyperbola semi-axis along the mirror axis (mm), default 21.57 (the issue's
            starting point: a mirror once listed for this rig).
        mirror_b_mm: hyperbola semi-axis across the axis (mm), default 32.49 (same source).
        focal_px: focal length of the perspective camera behind the mirror (pixels), default
            150 (chosen: gives ``gamma`` = 79.7 px, so that in P2's circle of bricks the robot
            at the centre measures 49-67 px to the bricks, P2 §3.2's goal range being 50-65 px).
        height_m: height of the single viewpoint above the floor (m), default 0.40 (chosen in
            the realistic 0.35-0.45 m range; calibrated so that P1's pixel thresholds mean
            17-100 cm, see :mod:`anticipation.calibration`).
        offset_m: viewpoint position in front of the rotation axis (m), default 0.12 (P2 §2.1).
        max_view_deg: largest ray angle from straight down that the mirror reflects (deg),
            default 100, i.e. 10 deg above the horizon (chosen for a "wide view" mirror; this
            hyperbola reaches it at a rim radius of 70 mm; a smaller mirror
            would cut the view below the horizon). Pixels beyond it are black.
        lens_view_deg: rays closer than this to straight down see the camera and lens
            reflected in the mirror (deg), default 18 (chosen: a 25 mm camera housing 78 mm,
            the focal distance ``2 c``, below the viewpoint). They render dark.
        noise_std: standard deviation of the Gaussian sensor noise per channel (grey levels
            0-255), default 3.0 (chosen).
        body: the robot's body boxes, default :data:`PIONEER_BODY`; ``()`` for none.
        texture_seed: seed of the floor texture (part of the world's appearance, not noise),
            default 0.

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
        offset_m: float = CAMERA_OFFSET,
        max_view_deg: float = 100.0,
        lens_view_deg: float = 18.0,
        noise_std: float = 3.0,
        body: tuple[BodyBox, ...] = PIONEER_BODY,
        texture_seed: int = 0,
    ) -> None:
        super().__init__(
            image_size=image_size,
            mirror_a_mm=mirror_a_mm,
            mirror_b_mm=mirror_b_mm,
            focal_px=focal_px,
            height_m=height_m,
            offset_m=offset_m,
            max_view_deg=max_view_deg,
            lens_view_deg=lens_view_deg,
        )
        self.noise_std = self._check("noise_std", noise_std, 0.0, 100.0, "grey levels")
        self.body = tuple(body)
        for i, box in enumerate(self.body):
            if not isinstance(box, BodyBox):
                raise ConfigError(
                    f"OmniCamera: parameter 'body[{i}]' = {box!r}; allowed: a BodyBox"
                )
        if isinstance(texture_seed, bool) or not isinstance(texture_seed, int | np.integer):
            raise ConfigError(
                f"OmniCamera: parameter 'texture_seed' = {texture_seed!r}; allowed: an int"
            )
        self.texture_seed = int(texture_seed)
        self._precompute()

    def _offset_range(self) -> tuple[float, float]:
        """The viewpoint must lie over the Pioneer's footprint."""
        return (-PIONEER_LENGTH / 2, PIONEER_LENGTH / 2)

    def params(self) -> dict:
        """The scalar constructor arguments and the derived ``xi``, ``gamma`` (for metadata)."""
        return {
            "image_size": self.image_size_px,
            "mirror_a_mm": self.mirror_a_mm,
            "mirror_b_mm": self.mirror_b_mm,
            "focal_px": self.focal_px,
            "height_m": self.height_m,
            "offset_m": self.offset_m,
            "max_view_deg": self.max_view_deg,
            "lens_view_deg": self.lens_view_deg,
            "noise_std": self.noise_std,
            "texture_seed": self.texture_seed,
            "n_body_boxes": len(self.body),
            "xi": self.xi,
            "gamma_px": self.gamma,
        }

    def visible(self, uv: np.ndarray) -> np.ndarray:
        """Whether image points ``(N, 2)`` ``(u, v)`` see the world (bool ``(N,)``).

        A point sees the world when its nearest pixel lies inside the mirror's disc and not on
        the lens reflection or the robot's body; points outside the image give ``False``.
        """
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        n = self.image_size_px
        ok = np.isfinite(uv).all(axis=1)
        j = np.rint(np.where(ok, uv[:, 0], -1)).astype(np.int64)
        i = np.rint(np.where(ok, uv[:, 1], -1)).astype(np.int64)
        inside = ok & (i >= 0) & (i < n) & (j >= 0) & (j < n)
        out = np.zeros(uv.shape[0], dtype=bool)
        out[inside] = self._ray_mask[i[inside], j[inside]]
        return out

    # ------------------------------------------------------------------ geometry

    def viewpoint(self, pose: Pose) -> np.ndarray:
        """World position ``(3,)`` (m) of the single viewpoint for robot ``pose``."""
        c, s = math.cos(pose.heading), math.sin(pose.heading)
        return np.array([pose.x + self.offset_m * c, pose.y + self.offset_m * s, self.height_m])

    def project(self, points_world: np.ndarray, pose: Pose) -> np.ndarray:
        """Project world points into the image.

        Args:
            points_world: ``(N, 3)`` points (m) in the world frame.
            pose: the robot's pose.

        Returns:
            float64 ``(N, 2)``: ``(u, v)`` = (column, row) in pixel-index coordinates (pixel
            ``(row i, col j)`` has its centre at ``(j, i)``); ``nan`` for points the model
            cannot image (beyond ``arccos(-xi)`` from straight down, or the viewpoint itself).
            Points outside the mirror's field of view still get coordinates (outside the disc).
        """
        pts = np.asarray(points_world, dtype=float).reshape(-1, 3)
        rel = pts - self.viewpoint(pose)
        c, s = math.cos(pose.heading), math.sin(pose.heading)
        fwd = c * rel[:, 0] + s * rel[:, 1]
        left = -s * rel[:, 0] + c * rel[:, 1]
        return self.image_of(fwd, left, rel[:, 2], np.linalg.norm(rel, axis=1))

    def _precompute(self) -> None:
        n = self.image_size_px
        dirs, disc, lens = self.pixel_rays()  # robot frame, unit vectors

        # The robot's body (fixed in the camera frame): nearest box hit per pixel.
        origin = np.array([self.offset_m, 0.0, self.height_m])
        body_t = np.full((n, n), np.inf)
        body_rgb = np.zeros((n, n, 3), dtype=np.float32)
        for box in self.body:
            lo = np.array([box.x[0], box.y[0], box.z[0]])
            hi = np.array([box.x[1], box.y[1], box.z[1]])
            t, axis, _ = _slab(origin, dirs.reshape(-1, 3), lo, hi)
            t = t.reshape(n, n)
            closer = t < body_t
            body_t = np.where(closer, t, body_t)
            normal = np.zeros((n * n, 3))
            d_flat = dirs.reshape(-1, 3)
            idx = np.arange(n * n)
            normal[idx, axis] = -np.sign(d_flat[idx, axis])
            shade = _AMBIENT + _DIFFUSE * np.clip(normal @ _LIGHT, 0.0, None)
            rgb = np.asarray(box.rgb, dtype=np.float32) * shade.reshape(n, n, 1).astype(np.float32)
            body_rgb = np.where(closer[..., None], rgb, body_rgb)
        body_hit = np.isfinite(body_t) & disc & ~lens

        fixed = np.zeros((n, n, 3), dtype=np.float32)
        fixed[lens & disc] = _LENS_RGB
        fixed[body_hit] = body_rgb[body_hit]
        rays = disc & ~lens & ~body_hit
        self._fixed_rgb = fixed
        self._disc = disc
        self._ray_mask = rays
        self._ray_flat = np.flatnonzero(rays)
        self._ray_index = np.full(n * n, -1, dtype=np.int64)
        self._ray_index[self._ray_flat] = np.arange(self._ray_flat.size)
        self._ray_index = self._ray_index.reshape(n, n)
        d = dirs.reshape(-1, 3)[self._ray_flat]
        self._dir_fwd, self._dir_left, self._dir_up = d[:, 0], d[:, 1], d[:, 2]
        self._down = d[:, 2] < -1e-12
        with np.errstate(divide="ignore"):
            self._t_floor = np.where(self._down, self.height_m / -d[:, 2], np.inf)
        t_fin = np.where(self._down, self._t_floor, 0.0)
        # floor hit relative to the viewpoint, robot frame (m); meaningful for down rays
        self._floor_fwd = t_fin * d[:, 0]
        self._floor_left = t_fin * d[:, 1]
        self._texture = _floor_texture(self.texture_seed)
        self._disc_flat = np.flatnonzero(disc)

    # ------------------------------------------------------------------ rendering

    def render(self, scene: Scene, pose: Pose, rng: np.random.Generator) -> np.ndarray:
        """Render the camera image of ``scene`` with the robot at ``pose``.

        Args:
            scene: the world (its own ``robot`` pose is ignored; ``pose`` is used).
            pose: the robot's pose (rotation axis, heading).
            rng: generator for the sensor noise (the only randomness).

        Returns:
            uint8 ``(H, W, 3)`` RGB image, ``(H, W) = image_size``; black outside the mirror.
        """
        n = self.image_size_px
        c, s = math.cos(pose.heading), math.sin(pose.heading)
        o = self.viewpoint(pose)
        dx = c * self._dir_fwd - s * self._dir_left
        dy = s * self._dir_fwd + c * self._dir_left
        dz = self._dir_up
        p = dx.size
        # kinds: 0 floor, 1 wall, 2 ceiling, 3 border, 4 brick
        kind = np.zeros(p, dtype=np.int8)
        t = self._t_floor.copy()
        hx = o[0] + c * self._floor_fwd - s * self._floor_left  # floor hits (down rays)
        hy = o[1] + s * self._floor_fwd + c * self._floor_left
        hz = np.zeros(p)

        # Room: rays going up, and down rays whose floor point lies beyond the walls.
        (x0, x1), (y0, y1), ceiling = _room_bounds(scene, o)
        down = self._down
        beyond = ~down | (hx <= x0) | (hx >= x1) | (hy <= y0) | (hy >= y1)
        idx = np.flatnonzero(beyond)
        if idx.size:
            ex, ey, ez = dx[idx], dy[idx], dz[idx]
            with np.errstate(divide="ignore", invalid="ignore"):
                tx = np.where(ex > 0, (x1 - o[0]) / ex, np.where(ex < 0, (x0 - o[0]) / ex, np.inf))
                ty = np.where(ey > 0, (y1 - o[1]) / ey, np.where(ey < 0, (y0 - o[1]) / ey, np.inf))
                tc = np.where(ez > 1e-12, (ceiling - o[2]) / ez, np.inf)
            tw = np.minimum(tx, ty)
            wall = tw < tc
            t[idx] = np.minimum(tw, tc)
            kind[idx] = np.where(wall, 1, 2)
            hx[idx] = o[0] + t[idx] * ex
            hy[idx] = o[1] + t[idx] * ey
            hz[idx] = o[2] + t[idx] * ez
            wall_x = np.zeros(p, dtype=bool)  # which wall (x = const or y = const) was hit
            wall_x[idx] = tx <= ty
        else:
            wall_x = np.zeros(p, dtype=bool)

        # Border: a down ray meets the low wall only if its floor point lies outside the
        # ellipse (the robot is inside); from outside, test every ray.
        if scene.border is not None:
            b = scene.border
            inside_vp = (o[0] / b.a) ** 2 + (o[1] / b.b) ** 2 < 1.0
            if inside_vp:
                cand = np.flatnonzero(down & ((hx / b.a) ** 2 + (hy / b.b) ** 2 >= 1.0))
            else:
                cand = np.arange(p)
            if cand.size:
                tb = _border_hits(o, dx[cand], dy[cand], dz[cand], b.a, b.b, _BORDER_HEIGHT_M)
                closer = tb < t[cand]
                sel = cand[closer]
                t[sel] = tb[closer]
                kind[sel] = 3
                hx[sel] = o[0] + t[sel] * dx[sel]
                hy[sel] = o[1] + t[sel] * dy[sel]
                hz[sel] = o[2] + t[sel] * dz[sel]

        # Bricks: each against the rays of its projected bounding rectangle.
        brick_id = np.full(p, -1, dtype=np.int64)
        brick_axis = np.zeros(p, dtype=np.int64)
        for k, (brick, cand) in enumerate(
            zip(scene.bricks, self._candidates(scene.bricks, pose), strict=True)
        ):
            if cand.size == 0:
                continue
            cy, sy = math.cos(brick.yaw), math.sin(brick.yaw)
            ol = np.array(
                [
                    cy * (o[0] - brick.x) + sy * (o[1] - brick.y),
                    -sy * (o[0] - brick.x) + cy * (o[1] - brick.y),
                    o[2],
                ]
            )
            cdx, cdy = dx[cand], dy[cand]
            dl = np.stack([cy * cdx + sy * cdy, -sy * cdx + cy * cdy, dz[cand]], axis=1)
            half_l, half_w, height = brick.size[0] / 2, brick.size[1] / 2, brick.size[2]
            tk, axis, _ = _slab(ol, dl, np.array([-half_l, -half_w, 0.0]), (half_l, half_w, height))
            closer = tk < t[cand]
            if not closer.any():
                continue
            sel = cand[closer]
            t[sel] = tk[closer]
            kind[sel] = 4
            brick_id[sel] = k
            ax = axis[closer]
            d_ax = dl[closer][np.arange(ax.size), ax]
            brick_axis[sel] = (ax + 1) * np.where(d_ax > 0, -1, 1)  # signed face, 1-based
            hx[sel] = o[0] + t[sel] * dx[sel]
            hy[sel] = o[1] + t[sel] * dy[sel]
            hz[sel] = o[2] + t[sel] * dz[sel]

        rgb = np.empty((p, 3), dtype=np.float32)
        # floor
        m = np.flatnonzero(kind == 0)
        if m.size:
            ix = np.floor(hx[m] * (1.0 / _TEXEL_M)).astype(np.int64) % _TEXTURE_N
            iy = np.floor(hy[m] * (1.0 / _TEXEL_M)).astype(np.int64) % _TEXTURE_N
            tex = self._texture[iy, ix]
            rgb[m] = _FLOOR_RGB * (1.0 + 0.12 * tex)[:, None]
        # walls: skirting board at the bottom, shading by the wall's normal
        m = np.flatnonzero(kind == 1)
        if m.size:
            nx = np.where(wall_x[m], -np.sign(dx[m]), 0.0)
            ny = np.where(wall_x[m], 0.0, -np.sign(dy[m]))
            shade = 0.8 + 0.2 * np.abs(nx * _LIGHT[0] + ny * _LIGHT[1]) / 0.43
            base = np.where((hz[m] < 0.10)[:, None], _SKIRT_RGB, _WALL_RGB)
            rgb[m] = base * shade[:, None].astype(np.float32)
        rgb[kind == 2] = _CEIL_RGB
        m = np.flatnonzero(kind == 3)
        if m.size:
            b = scene.border
            gx, gy = hx[m] / b.a**2, hy[m] / b.b**2
            norm = np.hypot(gx, gy)
            facing = -np.sign(gx * dx[m] + gy * dy[m])
            ndotl = facing * (gx * _LIGHT[0] + gy * _LIGHT[1]) / norm
            shade = 0.85 + 0.15 * np.clip(ndotl, 0.0, None)  # matt, brighter than the floor
            rgb[m] = _BORDER_RGB * shade[:, None].astype(np.float32)
        m = np.flatnonzero(kind == 4)
        if m.size:
            rgb[m] = self._shade_bricks(
                scene.bricks, brick_id[m], brick_axis[m], hx[m], hy[m], hz[m]
            )

        img = self._fixed_rgb.reshape(-1, 3).copy()
        img[self._ray_flat] = rgb
        if self.noise_std > 0:
            noise = rng.standard_normal((self._disc_flat.size, 3), dtype=np.float32)
            img[self._disc_flat] += self.noise_std * noise
        return np.clip(np.rint(img), 0, 255).astype(np.uint8).reshape(n, n, 3)

    def _candidates(self, bricks, pose: Pose) -> list[np.ndarray]:
        """Per brick, the indices of the rays inside its projected bounding rectangle (+2 px).

        The rectangle bounds the images of 9 points on each of the box's 12 edges; a box's image
        is enclosed by the images of its edges (the box never contains the viewpoint's
        vertical), and the 2 px margin covers the curvature between the samples.
        """
        if len(bricks) == 0:
            return []
        arr = np.array([(b.x, b.y, b.yaw, *b.size) for b in bricks])  # (K, 6)
        unit = _EDGE_SAMPLES  # (S, 3) in [-1, 1] x [-1, 1] x [0, 1]
        lx = unit[None, :, 0] * arr[:, None, 3] / 2
        ly = unit[None, :, 1] * arr[:, None, 4] / 2
        lz = unit[None, :, 2] * arr[:, None, 5]
        cy, sy = np.cos(arr[:, 2])[:, None], np.sin(arr[:, 2])[:, None]
        world = np.stack(
            [arr[:, None, 0] + cy * lx - sy * ly, arr[:, None, 1] + sy * lx + cy * ly, lz], -1
        )
        uv = self.project(world.reshape(-1, 3), pose).reshape(len(bricks), -1, 2)
        n = self.image_size_px
        out = []
        everything = np.arange(self._ray_flat.size)
        for k in range(len(bricks)):
            if not np.isfinite(uv[k]).all():
                out.append(everything)
                continue
            u_lo, v_lo = np.floor(uv[k].min(0) - 2.0).astype(int)
            u_hi, v_hi = np.ceil(uv[k].max(0) + 2.0).astype(int)
            u_lo, v_lo = max(u_lo, 0), max(v_lo, 0)
            u_hi, v_hi = min(u_hi, n - 1), min(v_hi, n - 1)
            if u_lo > u_hi or v_lo > v_hi:
                out.append(np.zeros(0, dtype=np.int64))
                continue
            idx = self._ray_index[v_lo : v_hi + 1, u_lo : u_hi + 1].ravel()
            out.append(idx[idx >= 0])
        return out

    def _shade_bricks(self, bricks, ids, signed_axis, hx, hy, hz) -> np.ndarray:
        """Colours of brick hits: tint per brick, Lambert shading per face, paper texture."""
        tints = np.stack([_brick_tint(b) for b in bricks])
        yaw = np.array([b.yaw for b in bricks])[ids]
        axis = np.abs(signed_axis) - 1
        sign = np.where(signed_axis < 0, -1.0, 1.0)
        cy, sy = np.cos(yaw), np.sin(yaw)
        nx = np.where(axis == 0, cy, np.where(axis == 1, -sy, 0.0)) * sign
        ny = np.where(axis == 0, sy, np.where(axis == 1, cy, 0.0)) * sign
        nz = np.where(axis == 2, 1.0, 0.0)
        shade = _AMBIENT + _DIFFUSE * np.clip(
            nx * _LIGHT[0] + ny * _LIGHT[1] + nz * _LIGHT[2], 0, 1
        )
        paper = 1.0 + 0.04 * np.sin(173.0 * hx + 61.0 * hz) * np.sin(149.0 * hy - 83.0 * hz)
        return (_BRICK_RGB * tints[ids]) * (shade * paper)[:, None].astype(np.float32)


def _edge_sample_points(per_edge: int = 9) -> np.ndarray:
    """Points on the 12 edges of the box [-1, 1] x [-1, 1] x [0, 1], ``(12 * per_edge, 3)``."""
    s = np.linspace(-1.0, 1.0, per_edge)
    one = np.ones_like(s)
    edges = []
    for ex, ey in ((1, 1), (1, -1), (-1, 1), (-1, -1)):  # vertical edges
        edges.append(np.stack([ex * one, ey * one, (s + 1) / 2], 1))
    for z in (0.0, 1.0):  # horizontal edges, bottom and top
        for ey in (1, -1):
            edges.append(np.stack([s, ey * one, z * one], 1))
        for ex in (1, -1):
            edges.append(np.stack([ex * one, s, z * one], 1))
    return np.concatenate(edges)


_EDGE_SAMPLES = _edge_sample_points()

_BORDER_HEIGHT_M = 0.06
"""Height of the arena border's low wall (m), chosen (P1 Fig. 3 draws it as a grey curve)."""
_ROOM_MARGIN_M = 1.5
"""The room's walls stand this far beyond everything in the scene (m), chosen."""
_ROOM_MIN_HALF_M = 2.5
"""Smallest half-extent of the room (m), chosen."""
_CEILING_M = 2.6
"""Ceiling height (m), chosen."""


def _room_bounds(scene: Scene, viewpoint: np.ndarray):
    """Room rectangle ``((x0, x1), (y0, y1))`` and ceiling height around the scene.

    The room depends on the scene only (its bricks, border and start pose), so it stays put
    while the robot moves; it grows only if the viewpoint would leave it (a robot driven far
    away from everything), keeping the viewpoint at least 0.5 m inside.
    """
    xs = [scene.robot.x] + [b.x for b in scene.bricks]
    ys = [scene.robot.y] + [b.y for b in scene.bricks]
    if scene.border is not None:
        xs += [-scene.border.a, scene.border.a]
        ys += [-scene.border.b, scene.border.b]
    cx, cy = (min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2
    hx = max((max(xs) - min(xs)) / 2 + _ROOM_MARGIN_M, _ROOM_MIN_HALF_M)
    hy = max((max(ys) - min(ys)) / 2 + _ROOM_MARGIN_M, _ROOM_MIN_HALF_M)
    x0, x1 = min(cx - hx, viewpoint[0] - 0.5), max(cx + hx, viewpoint[0] + 0.5)
    y0, y1 = min(cy - hy, viewpoint[1] - 0.5), max(cy + hy, viewpoint[1] + 0.5)
    return (x0, x1), (y0, y1), _CEILING_M


def _slab(origin: np.ndarray, dirs: np.ndarray, lo, hi):
    """Ray-box intersection (slab method) for rays ``origin + t * dirs`` (dirs ``(P, 3)``).

    Returns:
        ``(t, axis, inside)``: the entry distance (``inf`` when missed or behind the origin),
        the axis (0, 1, 2) of the entered face, and whether the origin lies inside the box.
    """
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / dirs
        t1 = (lo - origin) * inv
        t2 = (hi - origin) * inv
    tnear = np.fmin(t1, t2)
    tfar = np.fmax(t1, t2)
    # a ray parallel to a slab: inside the slab -> (-inf, inf), outside -> miss
    par = dirs == 0
    inside_slab = (origin >= lo) & (origin <= hi)
    tnear = np.where(par, np.where(inside_slab, -np.inf, np.inf), tnear)
    tfar = np.where(par, np.where(inside_slab, np.inf, -np.inf), tfar)
    axis = np.argmax(tnear, axis=1)
    t_in = tnear.max(axis=1)
    t_out = tfar.min(axis=1)
    hit = (t_out >= t_in) & (t_in > 0)
    return np.where(hit, t_in, np.inf), axis, bool(np.all(inside_slab))


def _border_hits(o, dx, dy, dz, a, b, height) -> np.ndarray:
    """Distance along each ray to the border wall ``(x/a)^2 + (y/b)^2 = 1``, ``0 <= z <= h``."""
    qa = (dx / a) ** 2 + (dy / b) ** 2
    qb = 2.0 * (o[0] * dx / a**2 + o[1] * dy / b**2)
    qc = (o[0] / a) ** 2 + (o[1] / b) ** 2 - 1.0
    disc = qb * qb - 4.0 * qa * qc
    ok = (disc >= 0) & (qa > 1e-12)
    sq = np.sqrt(np.where(ok, disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        best = np.full(dx.shape, np.inf)
        for sign in (-1.0, 1.0):
            tr = (-qb + sign * sq) / (2.0 * np.where(ok, qa, 1.0))
            z = o[2] + tr * dz
            valid = ok & (tr > 1e-9) & (z >= 0.0) & (z <= height)
            best = np.where(valid & (tr < best), tr, best)
    return best


def p2_camera(**overrides) -> OmniCamera:
    """P2's camera: ``OmniCamera(**P2_CAMERA_PARAMS, **overrides)`` (P2's mast-mounted mirror)."""
    return OmniCamera(**(P2_CAMERA_PARAMS | overrides))
