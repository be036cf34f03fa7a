"""A NAO-like pan-tilt head, a green cup moving in 3-D and a sheet of paper (P3 §II, §III).

This is the world of P3 (Wieser & Cheng, "Predictive action selector ..."): the head of a NAO
humanoid with its two joints, its top camera, a green cup moved in front of it and a sheet of
paper that can hide the cup. Perception code sees only what a real NAO delivers: the camera
image (:meth:`HeadWorld.observe`) and the joint readings (:meth:`HeadWorld.joints`); the cup's
pose (:meth:`HeadWorld.ground_truth`) is for evaluation only.

Frames and conventions
    World frame: origin at the neck joint, where the yaw and pitch axes of the NAO head
    intersect; x forward, y left, z up; metres. Head frame: the world frame rotated by
    ``R = Rz(yaw) @ Ry(pitch)``. Positive yaw turns the head to the left, positive pitch tilts it
    down (NAO's sign convention; ``Ry(pitch)`` maps the x axis to ``(cos p, 0, -sin p)``).

Joints (NAO H25 data sheet)
    HeadYaw in [-119.5°, +119.5°], HeadPitch in [-38.5°, +29.5°]. P3 feeds the network joint
    positions normalised to [0, 1] (P3 §II-A): ``p = (q - q_min) / (q_max - q_min)``. The
    yaw-dependent pitch limits of the real robot (its anti-collision table) are not modelled.

Camera
    The NAO top camera: 60.9° x 47.6° field of view, 640 x 480 pixels, mounted at
    (0.0587, 0, 0.0636) m in the head frame with its optical axis along the head's x axis (the
    real camera's 1.2° downward tilt of some NAO versions is left out). Pinhole projection:
    ``u = cx - fx * y_c / x_c``, ``v = cy - fy * z_c / x_c`` with ``fx = 320 / tan(30.45°)``,
    ``fy = 240 / tan(23.8°)``, ``(cx, cy) = (320, 240)``; ``u`` is the column (to the right) and
    ``v`` the row (downwards), continuous, with the image spanning ``[0, 640) x [0, 480)``.
    Normalised image coordinates (P3's ``v_f``) are ``(u / 640, v / 480)`` in [0, 1]², so the
    image centre is (0.5, 0.5).

Rendering
    Images are ray cast at a reduced resolution for speed (``render_scale``, default 1/4:
    160 x 120 pixels); the geometry stays that of the 640 x 480 camera: rendered pixel ``(i, j)``
    samples the full-resolution point ``((j + 0.5) / s, (i + 0.5) / s)``. Normalised coordinates
    are therefore the same at every render scale.

Head speed
    Each joint follows its commanded position as a position servo with a first-order lag
    (time constant :data:`SERVO_TAU_S`) and a velocity limit: ``dq/dt = clip((q_cmd - q) / tau,
    -v_max, v_max)`` with ``v_max = fraction_max_speed * (8.27, 7.19) rad/s`` (the NAO head
    motors' no-load speeds; ALMotion's ``setAngles`` scales them by a fraction, 0.15 by
    default here). This is integrated exactly between commands, so a large command takes several
    7 Hz samples to complete, as on the robot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from anticipation._seeding import SeedLike, resolve_rng
from anticipation.errors import ConfigError

YAW_LIMITS_RAD = (math.radians(-119.5), math.radians(119.5))
"""HeadYaw range (rad), NAO H25."""
PITCH_LIMITS_RAD = (math.radians(-38.5), math.radians(29.5))
"""HeadPitch range (rad), positive looks down."""
JOINT_LOW = np.array([YAW_LIMITS_RAD[0], PITCH_LIMITS_RAD[0]])
JOINT_HIGH = np.array([YAW_LIMITS_RAD[1], PITCH_LIMITS_RAD[1]])
MAX_SPEED_RAD_S = np.array([8.27, 7.19])
"""No-load speeds of the NAO head motors (yaw, pitch), rad/s."""
SERVO_TAU_S = 0.06
"""Time constant of the joint position servo (s)."""
SAMPLE_RATE_HZ = 7.0
"""P3 §III-A: joint positions (and images) are sampled at 7 Hz."""
DT_S = 1.0 / SAMPLE_RATE_HZ
CAMERA_OFFSET_M = np.array([0.0587, 0.0, 0.0636])
"""Top camera position in the head frame (m)."""
HOME_JOINTS_RAD = np.array([0.0, 0.0])
"""The home position (HP) of P3 Fig. 3: looking straight ahead."""


def normalise_joints(q_rad: np.ndarray) -> np.ndarray:
    """Map joint angles (rad) ``(..., 2)`` = (yaw, pitch) to [0, 1] (P3 §II-A)."""
    return (np.asarray(q_rad, dtype=float) - JOINT_LOW) / (JOINT_HIGH - JOINT_LOW)


def denormalise_joints(p: np.ndarray) -> np.ndarray:
    """Inverse of :func:`normalise_joints`: ``(..., 2)`` in [0, 1] to radians."""
    return JOINT_LOW + np.asarray(p, dtype=float) * (JOINT_HIGH - JOINT_LOW)


def head_rotation(yaw: float, pitch: float) -> np.ndarray:
    """Rotation head frame -> world frame, ``Rz(yaw) @ Ry(pitch)``, shape (3, 3)."""
    cy, sy = math.cos(yaw), math.sin(yaw)
    cp, sp = math.cos(pitch), math.sin(pitch)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    return rz @ ry


@dataclass(frozen=True)
class HeadCamera:
    """The NAO top camera as a pinhole camera on the head (see the module docstring).

    Attributes:
        hfov_deg: horizontal field of view (deg), default 60.9.
        vfov_deg: vertical field of view (deg), default 47.6.
        width: image width of the modelled camera (px), default 640.
        height: image height (px), default 480.
        offset_m: camera position in the head frame (m), default (0.0587, 0, 0.0636).
        render_scale: rendered pixels per camera pixel, in (0, 1]; default 0.25 (160 x 120).
    """

    hfov_deg: float = 60.9
    vfov_deg: float = 47.6
    width: int = 640
    height: int = 480
    offset_m: tuple[float, float, float] = (0.0587, 0.0, 0.0636)
    render_scale: float = 0.25

    def __post_init__(self) -> None:
        if not 0.0 < self.render_scale <= 1.0:
            raise ConfigError(
                f"HeadCamera: field 'render_scale' is {self.render_scale!r}; allowed (0, 1]"
            )
        for name in ("hfov_deg", "vfov_deg"):
            value = getattr(self, name)
            if not 0.0 < value < 180.0:
                raise ConfigError(f"HeadCamera: field {name!r} is {value!r}; allowed (0, 180)")

    @property
    def fx(self) -> float:
        """Horizontal focal length in full-resolution pixels."""
        return (self.width / 2) / math.tan(math.radians(self.hfov_deg) / 2)

    @property
    def fy(self) -> float:
        """Vertical focal length in full-resolution pixels."""
        return (self.height / 2) / math.tan(math.radians(self.vfov_deg) / 2)

    @property
    def render_shape(self) -> tuple[int, int]:
        """``(rows, columns)`` of rendered images."""
        return (
            max(1, round(self.height * self.render_scale)),
            max(1, round(self.width * self.render_scale)),
        )

    def pose(self, joints_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(R, origin)``: camera-to-world rotation (3, 3) and camera position (3,) m."""
        rot = head_rotation(float(joints_rad[0]), float(joints_rad[1]))
        return rot, rot @ np.asarray(self.offset_m, dtype=float)

    def project(self, points: np.ndarray, joints_rad: np.ndarray) -> np.ndarray:
        """Project world points to full-resolution pixel coordinates.

        Args:
            points: (N, 3) world points (m).
            joints_rad: (2,) head joints (yaw, pitch) in radians.

        Returns:
            (N, 2) ``(u, v)`` pixel coordinates (column, row) of the 640 x 480 image; points at
            or behind the camera plane give NaN.
        """
        rot, origin = self.pose(joints_rad)
        pc = (np.atleast_2d(points) - origin) @ rot  # rows: R^T (P - o)
        fwd = pc[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.width / 2 - self.fx * pc[:, 1] / fwd
            v = self.height / 2 - self.fy * pc[:, 2] / fwd
        out = np.stack([u, v], axis=1)
        out[fwd <= 1e-9] = np.nan
        return out

    def project_normalised(self, points: np.ndarray, joints_rad: np.ndarray) -> np.ndarray:
        """Like :meth:`project` but in normalised image coordinates ``(u / W, v / H)``."""
        return self.project(points, joints_rad) / np.array([self.width, self.height])

    def point_at(self, v_norm: np.ndarray, distance_m: float, joints_rad: np.ndarray) -> np.ndarray:
        """The world point (3,) seen at normalised image coordinates ``v_norm`` (2,).

        It lies on the pixel's ray at forward distance ``distance_m`` from the camera (along
        the optical axis), so ``project_normalised(point_at(v, d, q), q) == v``.
        """
        rot, origin = self.pose(joints_rad)
        u, v = float(v_norm[0]) * self.width, float(v_norm[1]) * self.height
        d = np.array([1.0, -(u - self.width / 2) / self.fx, -(v - self.height / 2) / self.fy])
        return origin + rot @ (d * distance_m)

    def ray_directions(self) -> np.ndarray:
        """Unit ray directions in the camera frame for every rendered pixel, (rows, cols, 3)."""
        rows, cols = self.render_shape
        u = (np.arange(cols) + 0.5) * (self.width / cols)
        v = (np.arange(rows) + 0.5) * (self.height / rows)
        uu, vv = np.meshgrid(u, v)
        d = np.stack(
            [
                np.ones_like(uu),
                -(uu - self.width / 2) / self.fx,
                -(vv - self.height / 2) / self.fy,
            ],
            axis=-1,
        )
        return d / np.linalg.norm(d, axis=-1, keepdims=True)


@dataclass(frozen=True)
class Cup:
    """A green cup: a vertical cylinder open at the top (m; RGB in [0, 1])."""

    radius: float = 0.04
    height: float = 0.10
    colour: tuple[float, float, float] = (0.25, 0.80, 0.20)


@dataclass(frozen=True)
class Sheet:
    """A vertical rectangular sheet of paper (default A4 portrait) facing the robot.

    The sheet lies in the plane ``x = center[0]`` (perpendicular to the robot's forward axis).

    Attributes:
        center: (x, y, z) of the sheet's centre in the world frame (m).
        width: horizontal extent (m), default 0.21.
        height: vertical extent (m), default 0.297.
        colour: RGB in [0, 1], white by default.
    """

    center: tuple[float, float, float] = (0.35, 0.0, 0.06)
    width: float = 0.21
    height: float = 0.297
    colour: tuple[float, float, float] = (0.93, 0.93, 0.90)


@dataclass(frozen=True)
class CupMotion:
    """A cup trajectory: piecewise-linear interpolation of waypoints, held after the last one.

    Attributes:
        times: (K,) strictly increasing waypoint times (s), first one 0.
        positions: (K, 3) cup centre positions (m) at those times.
    """

    times: np.ndarray
    positions: np.ndarray

    def __post_init__(self) -> None:
        t = np.asarray(self.times, dtype=float)
        p = np.asarray(self.positions, dtype=float)
        if t.ndim != 1 or p.shape != (t.size, 3) or t.size == 0:
            raise ConfigError(
                f"CupMotion: fields 'times' (K,) and 'positions' (K, 3) disagree: shapes "
                f"{t.shape} and {p.shape}"
            )
        if np.any(np.diff(t) <= 0):
            raise ConfigError("CupMotion: field 'times' must be strictly increasing")
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "positions", p)

    def position(self, t: float) -> np.ndarray:
        """Cup centre (3,) at time ``t`` (s)."""
        return np.array([np.interp(t, self.times, self.positions[:, k]) for k in range(3)])

    @property
    def duration(self) -> float:
        """Time of the last waypoint (s)."""
        return float(self.times[-1])

    @classmethod
    def static(cls, position: np.ndarray) -> CupMotion:
        """A cup that does not move."""
        return cls(np.array([0.0]), np.asarray(position, dtype=float)[None, :])

    @classmethod
    def linear(cls, start: np.ndarray, end: np.ndarray, duration_s: float, t0: float = 0.0):
        """Rest at ``start`` until ``t0``, move at constant velocity to ``end``, rest there."""
        if duration_s <= 0:
            raise ConfigError(f"CupMotion.linear: 'duration_s' is {duration_s}; allowed (0, inf)")
        times = [0.0, t0, t0 + duration_s] if t0 > 0 else [0.0, duration_s]
        pos = [start, start, end] if t0 > 0 else [start, end]
        return cls(np.array(times), np.array(pos, dtype=float))

    @classmethod
    def jumps(
        cls,
        targets: np.ndarray,
        hold_s: float,
        jump_s: float = 0.25,
    ) -> CupMotion:
        """Hold at each target for ``hold_s``, then move to the next one within ``jump_s``.

        Args:
            targets: (J, 3) successive cup positions (m).
            hold_s: resting time at each target (s).
            jump_s: duration of each fast move (s), default 0.25 (about 2 samples at 7 Hz).
        """
        targets = np.asarray(targets, dtype=float)
        times, pos = [0.0], [targets[0]]
        t = 0.0
        for k in range(1, len(targets)):
            t += hold_s
            times += [t, t + jump_s]
            pos += [targets[k - 1], targets[k]]
            t += jump_s
        times.append(t + hold_s)
        pos.append(targets[-1])
        return cls(np.array(times), np.array(pos))


def random_cup_position(
    rng: np.random.Generator,
    x_range: tuple[float, float] = (0.45, 0.75),
    yaw_deg: float = 25.0,
    pitch_deg: tuple[float, float] = (-15.0, 20.0),
) -> np.ndarray:
    """A random cup centre in front of the head, ``(3,)`` m.

    The direction from the neck is drawn uniformly in azimuth ``[-yaw_deg, yaw_deg]`` and in
    elevation-below-horizon ``pitch_deg`` (positive = below), the forward distance in
    ``x_range``; all such positions can be centred in the image within the joint limits.
    """
    x = rng.uniform(*x_range)
    az = math.radians(rng.uniform(-yaw_deg, yaw_deg))
    el = math.radians(rng.uniform(*pitch_deg))
    return np.array([x, x * math.tan(az), CAMERA_OFFSET_M[2] - x * math.tan(el)])


def home_cup_position(distance_m: float = 0.55) -> np.ndarray:
    """The cup position centred in the image with the head at home (P3 Fig. 3(a))."""
    return np.array([CAMERA_OFFSET_M[0] + distance_m, 0.0, CAMERA_OFFSET_M[2]])


@dataclass
class HeadServo:
    """Joint position servo with first-order lag and a velocity limit (module docstring).

    Attributes:
        tau_s: lag time constant (s), default :data:`SERVO_TAU_S`.
        fraction_max_speed: fraction of the motors' no-load speed, in (0, 1]; default 0.15.
    """

    tau_s: float = SERVO_TAU_S
    fraction_max_speed: float = 0.15

    def __post_init__(self) -> None:
        if not 0.0 < self.fraction_max_speed <= 1.0:
            raise ConfigError(
                f"HeadServo: field 'fraction_max_speed' is {self.fraction_max_speed!r}; "
                "allowed (0, 1]"
            )
        if not self.tau_s > 0.0:
            raise ConfigError(f"HeadServo: field 'tau_s' is {self.tau_s!r}; allowed (0, inf)")

    @property
    def v_max(self) -> np.ndarray:
        """Velocity limit per joint (rad/s)."""
        return self.fraction_max_speed * MAX_SPEED_RAD_S

    def advance(self, q: np.ndarray, q_cmd: np.ndarray, dt: float) -> np.ndarray:
        """Exact joint positions after ``dt`` seconds of following ``q_cmd`` from ``q`` (rad).

        While ``|q_cmd - q| > tau * v_max`` the joint moves at ``v_max``; below it the error
        decays as ``exp(-t / tau)``.
        """
        q = np.asarray(q, dtype=float).copy()
        err = np.asarray(q_cmd, dtype=float) - q
        sat = self.tau_s * self.v_max
        out = np.empty_like(q)
        for k in range(q.size):
            e, t = abs(err[k]), dt
            sgn = 1.0 if err[k] >= 0 else -1.0
            if e > sat[k]:
                t_sat = (e - sat[k]) / self.v_max[k]
                if t_sat >= t:
                    out[k] = q[k] + sgn * self.v_max[k] * t
                    continue
                e, t = sat[k], t - t_sat
            out[k] = q_cmd[k] - sgn * e * math.exp(-t / self.tau_s)
        return out


_BACKGROUND_TOP = np.array([0.62, 0.60, 0.58])
_BACKGROUND_BOTTOM = np.array([0.45, 0.38, 0.32])
_LIGHT = np.array([-0.5, 0.4, 0.75]) / np.linalg.norm([-0.5, 0.4, 0.75])


@dataclass
class HeadWorld:
    """The P3 world: head, camera, a moving cup and an optional sheet of paper.

    Args:
        motion: the cup's trajectory (default: static at :func:`home_cup_position`).
        sheet: an occluding sheet of paper, or ``None``.
        camera: the camera (default :class:`HeadCamera`).
        cup: the cup's shape and colour.
        servo: the joint speed model.
        image_noise: standard deviation of Gaussian pixel noise (fraction of full scale),
            default 0.01.
        joint_noise_rad: standard deviation of joint-reading noise (rad), default 0.
        seed: seed of the world's noise.
    """

    motion: CupMotion | None = None
    sheet: Sheet | None = None
    camera: HeadCamera = field(default_factory=HeadCamera)
    cup: Cup = field(default_factory=Cup)
    servo: HeadServo = field(default_factory=HeadServo)
    image_noise: float = 0.01
    joint_noise_rad: float = 0.0
    seed: SeedLike = None

    def __post_init__(self) -> None:
        if self.motion is None:
            self.motion = CupMotion.static(home_cup_position())
        self.rng = resolve_rng(self.seed)
        self._rays = self.camera.ray_directions()
        self.reset()

    # -- state -------------------------------------------------------------------------------
    def reset(self, joints_rad: np.ndarray | None = None) -> None:
        """Put the head at ``joints_rad`` (default home) at rest, time 0."""
        q = HOME_JOINTS_RAD if joints_rad is None else np.asarray(joints_rad, dtype=float)
        self.q = np.clip(q, JOINT_LOW, JOINT_HIGH).astype(float)
        self.q_cmd = self.q.copy()
        self.t = 0.0

    def command(self, p_cmd: np.ndarray) -> None:
        """Send new normalised joint positions ``(2,)`` in [0, 1] (clipped to the range)."""
        p = np.clip(np.asarray(p_cmd, dtype=float), 0.0, 1.0)
        self.q_cmd = denormalise_joints(p)

    def step(self, dt: float = DT_S) -> None:
        """Advance time by ``dt`` (s): the head follows its command, the cup its trajectory."""
        self.q = np.clip(self.servo.advance(self.q, self.q_cmd, dt), JOINT_LOW, JOINT_HIGH)
        self.t += dt

    # -- what the robot senses ---------------------------------------------------------------
    def joints(self) -> np.ndarray:
        """Joint readings, normalised to [0, 1], (2,) float (yaw, pitch)."""
        q = self.q
        if self.joint_noise_rad > 0:
            q = q + self.rng.normal(0.0, self.joint_noise_rad, size=2)
        return np.clip(normalise_joints(q), 0.0, 1.0)

    def observe(self) -> np.ndarray:
        """Render the camera image, uint8 ``(rows, cols, 3)`` (``camera.render_shape``)."""
        return render(
            self.camera,
            self._rays,
            self.q,
            self.motion.position(self.t),
            self.cup,
            self.sheet,
            self.rng,
            self.image_noise,
        )

    # -- evaluation only ---------------------------------------------------------------------
    def ground_truth(self) -> dict:
        """Evaluation-only state: cup position (m), its projection, visibility, joints (rad)."""
        cup = self.motion.position(self.t)
        v = self.camera.project_normalised(cup[None, :], self.q)[0]
        return {
            "t": self.t,
            "cup": cup,
            "cup_image": v,
            "joints_rad": self.q.copy(),
            "occluded": bool(self.sheet is not None and _sheet_hides(self, cup)),
        }


def _sheet_hides(world: HeadWorld, cup: np.ndarray) -> bool:
    """Whether the sheet lies on the line of sight from the camera to the cup centre."""
    _, origin = world.camera.pose(world.q)
    d = cup - origin
    t, _ = _hit_sheet(origin, d[None, :], world.sheet)
    return bool(np.isfinite(t[0]) and t[0] < 1.0)


def _hit_sheet(origin: np.ndarray, dirs: np.ndarray, sheet: Sheet) -> tuple[np.ndarray, None]:
    """Ray parameter of the hit with the sheet (plane x = const), ``inf`` where missed."""
    cx, cy, cz = sheet.center
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (cx - origin[0]) / dirs[:, 0]
    y = origin[1] + t * dirs[:, 1]
    z = origin[2] + t * dirs[:, 2]
    ok = (t > 0) & (np.abs(y - cy) <= sheet.width / 2) & (np.abs(z - cz) <= sheet.height / 2)
    return np.where(ok, t, np.inf), None


def _hit_cup(
    origin: np.ndarray, dirs: np.ndarray, centre: np.ndarray, cup: Cup
) -> tuple[np.ndarray, np.ndarray]:
    """Ray parameter of the first hit with the cup and a shading factor per ray."""
    n = dirs.shape[0]
    t_best = np.full(n, np.inf)
    shade = np.zeros(n)
    ox, oy = origin[0] - centre[0], origin[1] - centre[1]
    z0, z1 = centre[2] - cup.height / 2, centre[2] + cup.height / 2
    a = dirs[:, 0] ** 2 + dirs[:, 1] ** 2
    b = 2 * (ox * dirs[:, 0] + oy * dirs[:, 1])
    c = ox * ox + oy * oy - cup.radius**2
    disc = b * b - 4 * a * c
    ok = (disc >= 0) & (a > 1e-12)
    sq = np.sqrt(np.where(ok, disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        for sign, inner in ((-1.0, 0.55), (1.0, 0.35)):  # outer wall first, then the inside
            t = (-b + sign * sq) / (2 * a)
            z = origin[2] + t * dirs[:, 2]
            hit = ok & (t > 0) & (z >= z0) & (z <= z1) & (t < t_best)
            px = ox + t * dirs[:, 0]
            py = oy + t * dirs[:, 1]
            lam = (px * _LIGHT[0] + py * _LIGHT[1]) / cup.radius
            s = 0.45 + 0.55 * np.clip(lam, 0.0, 1.0) if sign < 0 else np.full(n, inner)
            t_best = np.where(hit, t, t_best)
            shade = np.where(hit, s, shade)
        # bottom (seen from below)
        t = (z0 - origin[2]) / dirs[:, 2]
        px = ox + t * dirs[:, 0]
        py = oy + t * dirs[:, 1]
        hit = (t > 0) & (px * px + py * py <= cup.radius**2) & (t < t_best)
    t_best = np.where(hit, t, t_best)
    shade = np.where(hit, 0.4, shade)
    return t_best, shade


_NOISE_BANKS: dict[int, np.ndarray] = {}


def _noise_slice(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` standard-normal values: a random window of a fixed bank (cheaper than drawing).

    The bank (8 frames' worth, float32) is drawn once per image size from a fixed seed; each
    frame takes a window at an offset drawn from ``rng``, so the noise still depends only on
    the world's seed.
    """
    bank = _NOISE_BANKS.get(n)
    if bank is None:
        bank = np.random.default_rng(20260101).standard_normal(8 * n, dtype=np.float32)
        _NOISE_BANKS[n] = bank
    start = int(rng.integers(0, 7 * n))
    return bank[start : start + n]


def render(
    camera: HeadCamera,
    rays: np.ndarray,
    joints_rad: np.ndarray,
    cup_pos: np.ndarray,
    cup: Cup,
    sheet: Sheet | None,
    rng: np.random.Generator,
    noise: float,
) -> np.ndarray:
    """Ray cast one image: background, cup, sheet; returns uint8 ``(rows, cols, 3)``.

    Args:
        camera: the camera model.
        rays: (rows, cols, 3) camera-frame ray directions (:meth:`HeadCamera.ray_directions`).
        joints_rad: (2,) head joints (rad).
        cup_pos: (3,) cup centre (m).
        cup: cup shape and colour.
        sheet: the occluder or ``None``.
        rng: generator for pixel noise.
        noise: pixel noise standard deviation (fraction of 255); Gaussian per pixel and
            channel (:func:`_noise_slice`).
    """
    rows, cols, _ = rays.shape
    rot, origin = camera.pose(joints_rad)
    dirs = rays.reshape(-1, 3) @ rot.T
    # background: a wall whose colour varies with the elevation of the ray
    w = np.clip(0.5 + dirs[:, 2], 0.0, 1.0)[:, None]
    img = w * _BACKGROUND_TOP + (1 - w) * _BACKGROUND_BOTTOM
    # only rays inside the cone that bounds the cup can hit it
    centre = np.asarray(cup_pos, dtype=float)
    to_cup = centre - origin
    dist = float(np.linalg.norm(to_cup))
    bound = math.hypot(cup.radius, cup.height / 2)
    t_cup = np.full(dirs.shape[0], np.inf)
    shade = np.zeros(dirs.shape[0])
    if dist > bound:
        near = np.nonzero(dirs @ (to_cup / dist) >= math.cos(math.asin(bound / dist)))[0]
    else:
        near = np.arange(dirs.shape[0])
    if near.size:
        t_cup[near], shade[near] = _hit_cup(origin, dirs[near], centre, cup)
    if sheet is not None:
        t_sheet, _ = _hit_sheet(origin, dirs, sheet)
    else:
        t_sheet = np.full(dirs.shape[0], np.inf)
    cup_px = np.isfinite(t_cup) & (t_cup < t_sheet)
    sheet_px = np.isfinite(t_sheet) & (t_sheet <= t_cup)
    img[cup_px] = shade[cup_px, None] * np.asarray(cup.colour)
    if sheet is not None:
        img[sheet_px] = np.asarray(sheet.colour)
    if noise > 0:
        img = img + noise * _noise_slice(rng, img.size).reshape(img.shape)
    return (np.clip(img, 0.0, 1.0) * 255 + 0.5).astype(np.uint8).reshape(rows, cols, 3)
