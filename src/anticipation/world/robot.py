"""The Pioneer 2-AT: skid-steer kinematics, speed noise and exact contact with bricks and border.

Kinematics (P1 §3.1, P2 §2.1; constants from ARIA/P2OS): the wheel
speeds ``vL, vR`` (mm/s) give the forward speed ``v = (vL + vR) / 2`` and the turn rate
``omega = (vR - vL) / W_EFF`` about the rotation axis, which lies at the centre of the
0.626 x 0.505 m footprint (bumpers included): ARIA's robot parameter file ``params/p2at.p``
gives RobotLength 626, RobotWidth 505, RobotLengthFront = RobotLengthRear = 313 mm and
DiffConvFactor 0.0034. With the speeds constant over an interval the axis moves on a circular
arc, integrated in closed form by :func:`arc`.

Speed noise (P1 §5: "the velocity fluctuates around +-6 mm/s"): during each interval every wheel
runs at its command plus an independent draw from a normal distribution with standard deviation
``sigma = noise_mm_s / 2``, truncated at ``+-noise_mm_s = +-2 sigma`` (draws outside are
redrawn): always within +-6 mm/s, standard deviation 0.88 sigma = 2.6 mm/s. A stop command
``(0, 0)`` is held exactly (the controller holds zero speed), but its noise is still drawn so
that the random stream does not depend on the commands.

Contact (exact, vectorised numpy): the footprint is a rectangle moving rigidly on the arc (a
rotation about the instantaneous centre of curvature, or a translation when ``omega == 0``).
Two convex polygons first touch when a vertex of one meets an edge of the other, so
:func:`move` solves in closed form when each robot vertex (a circle or a line) meets each brick
edge and each brick vertex (moving relative to the robot) meets each robot edge, keeping only
crossings *into* the other polygon, and when each robot vertex leaves the elliptic border (a
quartic in ``exp(i angle)``, polished by Newton steps; a line gives a quadratic). The earliest
such event is the contact; no obstacle can be passed through, however long the interval. The
robot stops at most :data:`CONTACT_TOL_M` (1 micrometre) of travel before the exact contact
(never beyond it), and the stop pose is checked with the separating-axis test.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np

from anticipation.errors import ConfigError, SceneError
from anticipation.world.footprint import (  # the footprint's names, re-exported here too
    CAMERA_OFFSET,  # noqa: F401
    PIONEER_LENGTH,
    PIONEER_WIDTH,
    camera_position,  # noqa: F401
    robot_polygon,
)
from anticipation.world.scene import (
    OVERLAP_TOL_M,
    Pose,
    Scene,
    brick_polygons,
    inside_ellipse,
    polygon_distance,
)

W_EFF = 0.588
"""Effective skid-steer wheel separation (m), from the firmware's DiffConvFactor 0.0034."""
INTERVAL_S = 2.0
"""Length of one movement interval (s) in P1 and P2."""
CONTACT_TOL_M = 1e-6
"""The robot stops within this much travel (m) before the exact contact point."""
ROBOT_RADIUS = math.hypot(PIONEER_LENGTH / 2, PIONEER_WIDTH / 2)
"""Distance (m) from the rotation axis to a corner of the footprint."""

_HL, _HW = PIONEER_LENGTH / 2, PIONEER_WIDTH / 2
_BODY = np.array([[_HL, _HW], [-_HL, _HW], [-_HL, -_HW], [_HL, -_HW]])  # CCW, body frame
_OMEGA_EPS = 1e-9  # rad/s: below this the motion is treated as a translation (< 1e-9 m error)
_T_EPS = 1e-6  # s: crossings this little in the past count as "now" (touching start poses)


@dataclass(frozen=True)
class MoveResult:
    """Outcome of one movement interval.

    Attributes:
        pose: the pose at the end of the interval, or where the robot stopped at a contact.
        executed: the wheel speeds actually run ``(vL, vR)`` (mm/s), command plus noise.
        contact: whether the robot touched a brick or the border during the interval.
        contact_with: ``"bricks[k]"`` (index in ``scene.bricks``) or ``"border"``; ``None``
            without contact.
        t_contact: time (s) from the start of the interval at which the robot stopped (the
            returned pose is ``arc(start, *executed, t_contact)``); ``None`` without contact.
    """

    pose: Pose
    executed: tuple[float, float]
    contact: bool
    contact_with: str | None
    t_contact: float | None


def body_velocity(vl: float, vr: float) -> tuple[float, float]:
    """Forward speed ``v`` (m/s) and turn rate ``omega`` (rad/s, CCW) of wheel speeds in mm/s."""
    return (vl + vr) / 2000.0, (vr - vl) / (1000.0 * W_EFF)


def _arc_xy(x: float, y: float, th: float, v: float, w: float, t: float):
    """Closed-form arc for scalars. Returns ``(x, y, heading)`` after time ``t``.

    The chord from start to end has length ``v t sinc(w t / 2)`` and direction
    ``th + w t / 2``; the series of ``sinc`` is used near 0 to stay exact for straight moves.
    """
    half = 0.5 * w * t
    sinc = 1.0 - half * half / 6.0 if abs(half) < 1e-6 else math.sin(half) / half
    chord = sinc * v * t
    mid = th + half
    return x + chord * math.cos(mid), y + chord * math.sin(mid), th + 2 * half


def arc(pose: Pose, vl: float, vr: float, dt: float = INTERVAL_S) -> Pose:
    """Exact pose after driving wheel speeds ``(vl, vr)`` (mm/s) for ``dt`` seconds.

    The axis moves on a circle of curvature ``omega / v`` (a straight line when ``vl == vr``);
    the heading grows by ``omega * dt`` and is not wrapped. Contact is not considered (see
    :func:`move`).

    Args:
        pose: the start pose.
        vl: left wheel speed (mm/s).
        vr: right wheel speed (mm/s).
        dt: duration (s), default one 2 s interval.

    Example:
        >>> p = arc(Pose(0.0, 0.0, 0.0), 50.0, 50.0, 2.0)
        >>> round(p.x, 6), p.y, p.heading
        (0.1, 0.0, 0.0)
    """
    v, w = body_velocity(vl, vr)
    return Pose(*_arc_xy(float(pose.x), float(pose.y), float(pose.heading), v, w, dt))


# --------------------------------------------------------------------------------------------
# Per-scene geometry, cached
# --------------------------------------------------------------------------------------------


class _Geometry:
    """Arrays derived from a scene once: brick corners, edges, outward normals, bounding discs."""

    def __init__(self, scene: Scene) -> None:
        self.polys = brick_polygons(scene.bricks)  # (K, 4, 2)
        self.edges = np.roll(self.polys, -1, axis=1) - self.polys
        e = self.edges
        n = np.stack([e[..., 1], -e[..., 0]], axis=-1)
        self.normals = n / np.linalg.norm(n, axis=-1, keepdims=True)  # outward for CCW
        self.axes = self.normals[:, :2]  # a rectangle's two edge normals are its SAT axes
        self.centres = self.polys.mean(axis=1)
        self.radii = np.linalg.norm(self.polys - self.centres[:, None], axis=-1).max(axis=1)
        self.border = scene.border


_CACHE: dict[int, tuple[weakref.ref, _Geometry]] = {}


def _geometry(scene: Scene) -> _Geometry:
    entry = _CACHE.get(id(scene))
    if entry is not None and entry[0]() is scene:
        return entry[1]
    geom = _Geometry(scene)
    if len(_CACHE) > 64:
        _CACHE.clear()
    _CACHE[id(scene)] = (weakref.ref(scene), geom)
    return geom


# --------------------------------------------------------------------------------------------
# Contact events
# --------------------------------------------------------------------------------------------


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _robot_edges(robot: np.ndarray, heading: float) -> tuple[np.ndarray, np.ndarray]:
    """Edge vectors ``(4, 2)`` and outward unit normals ``(4, 2)`` of the footprint."""
    c, s = math.cos(heading), math.sin(heading)
    edges = np.roll(robot, -1, axis=0) - robot
    normals = np.array([[-s, c], [-c, -s], [s, -c], [c, s]])  # left, rear, right, front
    return edges, normals


def _circle_segment_events(pts, c, a, e, n, w, dt):
    """Earliest time each point ``pts (P, 2)`` rotating about ``c`` at ``w`` enters an edge.

    Edges are ``a + s e`` (``(E, 2)``) with outward normals ``n``. Returns ``(P, E)`` times,
    ``inf`` where no entering crossing happens within ``[0, dt]``.
    """
    rel = pts - c  # (P, 2)
    r2 = (rel * rel).sum(-1)[:, None]  # (P, 1)
    alpha = np.arctan2(rel[:, 1], rel[:, 0])[:, None]
    acx, acy = a[:, 0] - c[0], a[:, 1] - c[1]  # (E,)
    ex, ey, nx, ny = e[:, 0], e[:, 1], n[:, 0], n[:, 1]
    aa = ex * ex + ey * ey
    bb = ex * acx + ey * acy
    disc = (bb * bb)[None] - aa[None] * ((acx * acx + acy * acy)[None] - r2)  # (P, E)
    ok = disc >= 0
    sq = np.sqrt(np.where(ok, disc, 0.0))
    s = np.stack([-bb - sq, -bb + sq]) / aa  # (2, P, E) both intersections
    valid = ok & (s >= -1e-12) & (s <= 1 + 1e-12)
    qx = acx + s * ex  # intersection point relative to the centre
    qy = acy + s * ey
    entering = w * (qx * ny - qy * nx) < 0  # velocity w x q against the outward normal
    sgn = 1.0 if w > 0 else -1.0
    d = np.mod((np.arctan2(qy, qx) - alpha) * sgn + np.pi, 2 * np.pi) - np.pi  # (-pi, pi]
    wa = abs(w)
    d = np.where(d >= 0, d, np.where(d >= -_T_EPS * wa, 0.0, d + 2 * np.pi))
    t = d / wa
    t = np.where(valid & entering & (t <= dt), t, np.inf)
    return t.min(axis=0)


def _line_segment_events(pts, u, a, e, n, dt):
    """Earliest time each point ``pts (P, 2)`` moving at ``u (2,)`` enters an edge ``a + s e``."""
    d = a[None] - pts[:, None]  # (P, E, 2)
    den = _cross(u, e)[None, :]  # (1, E)
    safe = np.where(den == 0, 1.0, den)
    t = _cross(d, e[None]) / safe
    s = _cross(d, np.broadcast_to(u, d.shape)) / safe
    entering = (n @ u)[None, :] < 0
    valid = (den != 0) & entering & (s >= -1e-12) & (s <= 1 + 1e-12)
    valid &= (t >= -_T_EPS * max(np.hypot(*u), 1e-300)) & (t <= dt)
    return np.where(valid, np.maximum(t, 0.0), np.inf)


def _ellipse_exit_rotation(pts, c, w, dt, a, b):
    """Earliest time a point of ``pts (P, 2)`` rotating about ``c`` leaves the ellipse."""
    sgn = 1.0 if w > 0 else -1.0
    best = math.inf
    cx, cy = float(c[0]), float(c[1])
    for px, py in pts:
        rx, ry = px - cx, py - cy
        r = math.hypot(rx, ry)
        alpha = math.atan2(ry, rx)
        k0 = cx * cx / a**2 + cy * cy / b**2 + 0.5 * r * r * (1 / a**2 + 1 / b**2) - 1
        k1, k2 = 2 * r * cx / a**2, 2 * r * cy / b**2
        k3 = 0.5 * r * r * (1 / a**2 - 1 / b**2)
        coeffs = np.array([k3, k1 - 1j * k2, 2 * k0, k1 + 1j * k2, k3])
        nz = np.nonzero(np.abs(coeffs) > 1e-15 * np.abs(coeffs).max())[0]
        if nz.size == 0 or nz[0] == nz[-1] == 4:
            continue
        roots = np.roots(coeffs[nz[0] :])
        for z in roots:
            if abs(abs(z) - 1) > 1e-3:
                continue
            uu = math.atan2(z.imag, z.real)
            for _ in range(4):  # Newton polish of f(u) = 0
                f = k0 + k1 * math.cos(uu) + k2 * math.sin(uu) + k3 * math.cos(2 * uu)
                fp = -k1 * math.sin(uu) + k2 * math.cos(uu) - 2 * k3 * math.sin(2 * uu)
                if fp == 0:
                    break
                uu -= f / fp
            f = k0 + k1 * math.cos(uu) + k2 * math.sin(uu) + k3 * math.cos(2 * uu)
            fp = -k1 * math.sin(uu) + k2 * math.cos(uu) - 2 * k3 * math.sin(2 * uu)
            if abs(f) > 1e-9 or fp * w <= 0:  # not a root, or entering / tangent
                continue
            d = (uu - alpha) * sgn
            d = (d + math.pi) % (2 * math.pi) - math.pi
            if d < 0:
                d = 0.0 if d / abs(w) >= -_T_EPS else d + 2 * math.pi
            t = d / abs(w)
            if t <= dt:
                best = min(best, t)
    return best


def _ellipse_exit_line(pts, u, dt, a, b):
    """Earliest time a point of ``pts (P, 2)`` moving at ``u`` leaves the ellipse."""
    qa = (u[0] / a) ** 2 + (u[1] / b) ** 2
    qb = 2 * (pts[:, 0] * u[0] / a**2 + pts[:, 1] * u[1] / b**2)
    qc = (pts[:, 0] / a) ** 2 + (pts[:, 1] / b) ** 2 - 1
    disc = qb * qb - 4 * qa * qc
    t = (-qb + np.sqrt(np.maximum(disc, 0.0))) / (2 * qa)  # the exit root
    ok = (disc > 0) & (t >= -_T_EPS * math.hypot(*u)) & (t <= dt)
    return float(np.where(ok, np.maximum(t, 0.0), np.inf).min())


def first_contact(
    scene: Scene, pose: Pose, v: float, w: float, dt: float
) -> tuple[float, str | None]:
    """Earliest time (s) in ``[0, dt]`` at which the moving footprint touches an obstacle.

    Args:
        scene: the scene (bricks and border).
        pose: the start pose.
        v: forward speed (m/s).
        w: turn rate (rad/s, CCW).
        dt: duration (s).

    Returns:
        ``(t, what)``: the time of the first contact and ``"bricks[k]"`` or ``"border"``;
        ``(inf, None)`` when the robot stays clear for the whole interval.
    """
    geom = _geometry(scene)
    if v == 0 and w == 0:
        return math.inf, None
    rotating = abs(w) > _OMEGA_EPS
    # Broad phase: everything the footprint sweeps lies in this disc.
    mx, my, _ = _arc_xy(pose.x, pose.y, pose.heading, v, w, dt / 2)
    reach = ROBOT_RADIUS + abs(v) * dt / 2
    robot = robot_polygon(pose)
    c = _icc(pose, v, w) if rotating else None
    u = v * np.array([math.cos(pose.heading), math.sin(pose.heading)])
    t_best, what = math.inf, None
    k = len(geom.polys)
    if k:
        near = np.hypot(geom.centres[:, 0] - mx, geom.centres[:, 1] - my) <= reach + geom.radii
        idx = np.nonzero(near)[0]
        if idx.size:
            polys = geom.polys[idx].reshape(-1, 2)
            a, e = polys, geom.edges[idx].reshape(-1, 2)
            n = geom.normals[idx].reshape(-1, 2)
            r_edges, r_norm = _robot_edges(robot, pose.heading)
            if rotating:
                t1 = _circle_segment_events(robot, c, a, e, n, w, dt)  # (4, 4m)
                t2 = _circle_segment_events(polys, c, robot, r_edges, r_norm, -w, dt)  # (4m, 4)
            else:
                t1 = _line_segment_events(robot, u, a, e, n, dt)
                t2 = _line_segment_events(polys, -u, robot, r_edges, r_norm, dt)
            per_brick = np.minimum(
                t1.reshape(4, idx.size, 4).min(axis=(0, 2)),
                t2.reshape(idx.size, 4, 4).min(axis=(1, 2)),
            )
            j = int(np.argmin(per_brick))
            if per_brick[j] < t_best:
                t_best, what = float(per_brick[j]), f"bricks[{int(idx[j])}]"
    border = geom.border
    if border is not None:
        s = math.hypot(mx / border.a, my / border.b)
        if (1 - s) * min(border.a, border.b) < reach:  # the disc may reach the border
            if rotating:
                t = _ellipse_exit_rotation(robot, c, w, dt, border.a, border.b)
            else:
                t = _ellipse_exit_line(robot, u, dt, border.a, border.b)
            if t < t_best:
                t_best, what = t, "border"
    return t_best, what


def _icc(pose: Pose, v: float, w: float) -> np.ndarray:
    """Instantaneous centre of curvature ``(2,)`` (m) of motion ``(v, w)`` with ``w != 0``."""
    radius = v / w
    return np.array(
        [pose.x - radius * math.sin(pose.heading), pose.y + radius * math.cos(pose.heading)]
    )


def _rect_depth(robot, heading, polys, axes):
    """Separating-axis overlap (m) of the robot rectangle with each of ``polys (K, 4, 2)``.

    ``axes (K, 2, 2)`` are the bricks' two edge directions; the robot's are its heading and
    its normal. Same meaning as :func:`~anticipation.world.scene.penetration_depth`.
    """
    c, s = math.cos(heading), math.sin(heading)
    own = np.array([[c, s], [-s, c]])
    ax = np.concatenate([np.broadcast_to(own, axes.shape), axes], axis=1)  # (K, 4, 2)
    pr = ax @ robot.T  # (K, 4, 4)
    pb = ax @ polys.transpose(0, 2, 1)
    return (np.minimum(pr.max(-1), pb.max(-1)) - np.maximum(pr.min(-1), pb.min(-1))).min(-1)


def overlap(scene: Scene, pose: Pose) -> str | None:
    """What the footprint at ``pose`` overlaps (deeper than ``OVERLAP_TOL_M``), else ``None``.

    Returns ``"bricks[k]"`` for the first overlapping brick, or ``"border"`` when a corner lies
    outside the border.
    """
    geom = _geometry(scene)
    robot = robot_polygon(pose)
    if len(geom.polys):
        near = np.hypot(geom.centres[:, 0] - pose.x, geom.centres[:, 1] - pose.y)
        idx = np.nonzero(near <= ROBOT_RADIUS + geom.radii)[0]
        if idx.size:
            depth = _rect_depth(robot, pose.heading, geom.polys[idx], geom.axes[idx])
            bad = np.nonzero(depth > OVERLAP_TOL_M)[0]
            if bad.size:
                return f"bricks[{int(idx[bad[0]])}]"
    b = geom.border
    if b is not None:
        q = (robot[:, 0] / b.a) ** 2 + (robot[:, 1] / b.b) ** 2
        if (q > 1 + 2 * OVERLAP_TOL_M / min(b.a, b.b)).any():
            return "border"
    return None


def _draw_noise(rng: np.random.Generator | None, noise_mm_s: float) -> np.ndarray:
    if noise_mm_s == 0:
        return np.zeros(2)
    if rng is None:
        raise ConfigError(
            f"move: noise_mm_s = {noise_mm_s!r} needs a numpy Generator as rng; got None "
            "(pass rng=np.random.default_rng(seed), or noise_mm_s=0 for exact speeds)"
        )
    z = rng.standard_normal(2)
    while (np.abs(z) > 2).any():  # truncate at +-2 sigma by redrawing
        out = np.abs(z) > 2
        z[out] = rng.standard_normal(int(out.sum()))
    return z * (noise_mm_s / 2)


def move(
    scene: Scene,
    pose: Pose,
    vl: float,
    vr: float,
    dt: float = INTERVAL_S,
    rng: np.random.Generator | None = None,
    noise_mm_s: float = 6.0,
) -> MoveResult:
    """Drive the wheel commands ``(vl, vr)`` (mm/s) for ``dt`` s, stopping at a contact.

    The executed speeds are the command plus seeded noise (module docstring); the robot moves on
    the exact arc of the executed speeds and stops within ``CONTACT_TOL_M`` of travel before it
    would touch a brick or leave the border.

    Args:
        scene: the world (bricks, optional border).
        pose: the start pose; its footprint must not overlap anything.
        vl: commanded left wheel speed (mm/s).
        vr: commanded right wheel speed (mm/s).
        dt: duration (s), default 2 s (P1 §3.1).
        rng: the generator of the speed noise (required when ``noise_mm_s > 0``).
        noise_mm_s: the noise's bound (mm/s); the standard deviation is half of it. 0 disables.

    Returns:
        A :class:`MoveResult`.

    Raises:
        ConfigError: a non-finite speed or duration, a negative duration or noise bound.
        SceneError: the start pose overlaps a brick or lies outside the border.
    """
    for name, value in (("vl", vl), ("vr", vr), ("dt", dt), ("noise_mm_s", noise_mm_s)):
        if not math.isfinite(value):
            raise ConfigError(f"move: {name} = {value!r} is not finite; allowed: a finite number")
    if dt < 0 or noise_mm_s < 0:
        raise ConfigError(f"move: dt = {dt!r}, noise_mm_s = {noise_mm_s!r}; allowed: both >= 0")
    noise = _draw_noise(rng, noise_mm_s)
    if vl == 0 and vr == 0:
        ex = (0.0, 0.0)
    else:
        ex = (float(vl + noise[0]), float(vr + noise[1]))
    hit = overlap(scene, pose)
    if hit is not None:
        raise SceneError(
            f"move: the start pose ({pose.x:g}, {pose.y:g}, {pose.heading:g} rad) overlaps {hit}; "
            "allowed: a pose whose footprint is clear of the bricks and inside the border"
        )
    v, w = body_velocity(*ex)
    t_hit, what = first_contact(scene, pose, v, w, dt)
    if what is None:
        return MoveResult(arc(pose, *ex, dt), ex, False, None, None)
    speed = abs(v) + abs(w) * ROBOT_RADIUS  # bound on the speed of every footprint point
    t_stop = max(0.0, t_hit - CONTACT_TOL_M / speed)
    end = arc(pose, *ex, t_stop)
    if overlap(scene, end) is not None:  # pragma: no cover - numerical safety net
        lo, hi = 0.0, t_stop
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if overlap(scene, arc(pose, *ex, mid)) is None else (lo, mid)
        t_stop, end = lo, arc(pose, *ex, lo)
    return MoveResult(end, ex, True, what, t_stop)


# --------------------------------------------------------------------------------------------
# Ground truth for evaluation (never used by mental simulation)
# --------------------------------------------------------------------------------------------


def distance_to_front_obstacle(scene: Scene, pose: Pose, max_m: float = 100.0) -> float:
    """How far (m) the robot can drive straight ahead before its front touches a brick.

    The behavioural distance of P1 §4.1 (time to contact times speed): from the front bumper
    to the nearest brick inside the robot's 0.505 m wide corridor straight ahead. The border is
    ignored. Returns ``inf`` when no brick lies within ``max_m``.
    """
    geom = _geometry(scene)
    if not len(geom.polys):
        return math.inf
    robot = robot_polygon(pose)
    u = np.array([math.cos(pose.heading), math.sin(pose.heading)])
    a, e, n = (x.reshape(-1, 2) for x in (geom.polys, geom.edges, geom.normals))
    r_edges, r_norm = _robot_edges(robot, pose.heading)
    t1 = _line_segment_events(robot, u, a, e, n, max_m).min()
    t2 = _line_segment_events(a, -u, robot, r_edges, r_norm, max_m).min()
    return float(min(t1, t2))


def brick_clearance(scene: Scene, pose: Pose) -> float:
    """Smallest distance (m) between the footprint at ``pose`` and any brick (``inf``: none)."""
    geom = _geometry(scene)
    if not len(geom.polys):
        return math.inf
    robot = robot_polygon(pose)
    return float(polygon_distance(np.broadcast_to(robot, geom.polys.shape), geom.polys).min())


def border_inside(scene: Scene, pose: Pose) -> bool:
    """Whether the footprint at ``pose`` lies inside the border (``True`` without a border)."""
    b = scene.border
    return b is None or bool(inside_ellipse(robot_polygon(pose), b.a, b.b).all())


def sector_distances(
    scene: Scene,
    pose: Pose,
    centres_deg: tuple[float, ...] = (36.0, 0.0, -36.0),
    width_deg: float = 36.0,
) -> np.ndarray:
    """Ground-truth distance (m) from the rotation axis to the nearest brick in angular sectors.

    The metric counterpart of the image sectors of P1 §4.2 (Fig. 12) and P2 §2.4: for each
    sector (centred ``centres_deg`` from the heading, CCW = robot's left, ``width_deg`` wide)
    the exact distance from the axis to the closest point of any brick footprint inside the
    wedge; ``inf`` when the wedge holds no brick. The default is P1's (left, front, right).

    Returns:
        float64 array ``(len(centres_deg),)`` (m).
    """
    geom = _geometry(scene)
    out = np.full(len(centres_deg), np.inf)
    if not len(geom.polys):
        return out
    o = np.array([pose.x, pose.y])
    a = geom.polys.reshape(-1, 2) - o  # edge starts, relative to the axis
    e = geom.edges.reshape(-1, 2)
    t = np.clip(-(a * e).sum(-1) / (e * e).sum(-1), 0.0, 1.0)
    closest = a + t[:, None] * e
    half = math.radians(width_deg) / 2
    for i, cdeg in enumerate(centres_deg):
        mid = pose.heading + math.radians(cdeg)
        cands = [closest, a]
        for ang in (mid - half, mid + half):  # ray-edge intersections
            d = np.array([math.cos(ang), math.sin(ang)])
            den = _cross(d, e)
            safe = np.where(den == 0, 1.0, den)
            s = _cross(a, d) / safe  # a + s e on the ray through the origin
            rr = _cross(a, e) / safe
            ok = (den != 0) & (s >= 0) & (s <= 1) & (rr >= 0)
            cands.append(np.where(ok[:, None], a + s[:, None] * e, np.nan))
        pts = np.concatenate(cands)
        ang = np.arctan2(pts[:, 1], pts[:, 0])
        inside = np.abs(np.mod(ang - mid + np.pi, 2 * np.pi) - np.pi) <= half + 1e-12
        r = np.hypot(pts[:, 0], pts[:, 1])
        r = r[inside & np.isfinite(r)]
        if r.size:
            out[i] = r.min()
    return out
