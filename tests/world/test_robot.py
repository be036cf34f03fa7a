"""Pioneer kinematics, speed noise, exact contact and the ground-truth helpers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from anticipation.errors import ConfigError, SceneError
from anticipation.world.robot import (
    CAMERA_OFFSET,
    CONTACT_TOL_M,
    INTERVAL_S,
    PIONEER_LENGTH,
    PIONEER_WIDTH,
    W_EFF,
    arc,
    body_velocity,
    brick_clearance,
    camera_position,
    distance_to_front_obstacle,
    move,
    overlap,
    robot_polygon,
    sector_distances,
)
from anticipation.world.scene import (
    NF_ORIENTATIONS,
    OVERLAP_TOL_M,
    Border,
    Brick,
    Pose,
    Scene,
    brick_polygons,
    penetration_depth,
    polygon_distance,
)

ON_END = NF_ORIENTATIONS["on_end"]
speeds = st.floats(-300, 300, allow_nan=False)
poses = st.builds(
    Pose,
    st.floats(-5, 5, allow_nan=False),
    st.floats(-5, 5, allow_nan=False),
    st.floats(-7, 7, allow_nan=False),
)


def test_constants():
    assert (PIONEER_LENGTH, PIONEER_WIDTH, W_EFF, CAMERA_OFFSET, INTERVAL_S) == (
        0.626,
        0.505,
        0.588,
        0.12,
        2.0,
    )
    assert body_velocity(20.0, 50.0) == pytest.approx((0.035, 0.030 / 0.588))


@settings(max_examples=200, deadline=None)
@given(poses, speeds, speeds, st.floats(0, 10))
def test_arc_matches_closed_form_circle(pose, vl, vr, dt):
    """Reference: the textbook ICC form x' = x + R (sin(th + w t) - sin th), etc."""
    v, w = (vl + vr) / 2000, (vr - vl) / 588
    got = arc(pose, vl, vr, dt)
    if abs(w * dt) < 1e-6:  # the ICC form is ill-conditioned; use the straight line + rotation
        ref = (
            pose.x + v * dt * math.cos(pose.heading + w * dt / 2),
            pose.y + v * dt * math.sin(pose.heading + w * dt / 2),
        )
        tol = 1e-9 + abs(v * dt) * (w * dt) ** 2
    else:
        r = v / w
        th1 = pose.heading + w * dt
        ref = (
            pose.x + r * (math.sin(th1) - math.sin(pose.heading)),
            pose.y - r * (math.cos(th1) - math.cos(pose.heading)),
        )
        tol = 1e-9 * (1 + abs(r))
    assert got.x == pytest.approx(ref[0], abs=tol)
    assert got.y == pytest.approx(ref[1], abs=tol)
    assert got.heading == pytest.approx(pose.heading + w * dt, abs=1e-12)


@settings(max_examples=100, deadline=None)
@given(poses, speeds, speeds, st.floats(0, 5), st.floats(0, 5))
def test_arc_composes(pose, vl, vr, t1, t2):
    a = arc(arc(pose, vl, vr, t1), vl, vr, t2)
    b = arc(pose, vl, vr, t1 + t2)
    assert (a.x, a.y, a.heading) == pytest.approx((b.x, b.y, b.heading), abs=1e-9)


def test_arc_examples():
    p = arc(Pose(0.0, 0.0, 0.0), 50.0, 50.0, 2.0)
    assert (p.x, p.y, p.heading) == pytest.approx((0.1, 0.0, 0.0))
    spin = arc(Pose(1.0, 2.0, 0.0), -40.0, 40.0, 2.0)  # P2 §2.7: 5 steps = 72 deg (approx.)
    assert (spin.x, spin.y) == pytest.approx((1.0, 2.0))
    assert math.degrees(5 * spin.heading) == pytest.approx(5 * 2 * 0.08 / 0.588 * 180 / math.pi)


def test_robot_polygon_and_camera():
    poly = robot_polygon(Pose(1.0, 2.0, math.pi / 2))
    np.testing.assert_allclose(
        poly, [[0.7475, 2.313], [0.7475, 1.687], [1.2525, 1.687], [1.2525, 2.313]], atol=1e-12
    )
    assert camera_position(Pose(1.0, 2.0, math.pi / 2)) == pytest.approx((1.0, 2.12))


# ---- noise --------------------------------------------------------------------------------


def test_speed_noise_distribution():
    rng = np.random.default_rng(3)
    empty = Scene("empty", Pose(0.0, 0.0, 0.0))
    ex = np.array([move(empty, empty.robot, 40.0, -20.0, 2.0, rng).executed for _ in range(4000)])
    noise = ex - [40.0, -20.0]
    assert np.abs(noise).max() <= 6.0
    assert np.abs(noise.mean(axis=0)).max() < 0.15
    # normal, sigma = 3 mm/s, truncated at 2 sigma: std = 0.8796 sigma
    np.testing.assert_allclose(noise.std(axis=0), 0.8796 * 3.0, rtol=0.05)
    assert abs(np.corrcoef(noise.T)[0, 1]) < 0.06  # the two wheels independently


def test_stop_command_holds_and_noise_is_seeded():
    empty = Scene("empty", Pose(0.0, 0.0, 0.0))
    r = move(empty, empty.robot, 0.0, 0.0, 2.0, np.random.default_rng(0))
    assert r.executed == (0.0, 0.0) and r.pose == empty.robot
    a = move(empty, empty.robot, 20.0, 20.0, 2.0, np.random.default_rng(7))
    b = move(empty, empty.robot, 20.0, 20.0, 2.0, np.random.default_rng(7))
    assert a == b
    exact = move(empty, empty.robot, 20.0, 40.0, 2.0, None, noise_mm_s=0.0)
    assert exact.executed == (20.0, 40.0) and exact.pose == arc(empty.robot, 20.0, 40.0)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"vl": math.nan}, "move: vl = nan is not finite; allowed: a finite number"),
        ({"dt": -1.0}, "move: dt = -1.0, noise_mm_s = 6.0; allowed: both >= 0"),
        ({"rng": None}, "move: noise_mm_s = 6.0 needs a numpy Generator as rng; got None"),
    ],
)
def test_move_errors(kwargs, message):
    empty = Scene("empty", Pose(0.0, 0.0, 0.0))
    args = {"vl": 20.0, "vr": 20.0, "dt": 2.0, "rng": np.random.default_rng(0)} | kwargs
    with pytest.raises(ConfigError) as info:
        move(empty, empty.robot, **args)
    assert str(info.value).startswith(message)


def test_move_refuses_overlapping_start():
    scene = Scene("s", Pose(0.0, 0.0, 0.0), (Brick(2.0, 0.0, 0.0),))
    with pytest.raises(SceneError, match="overlaps bricks\\[0\\]"):
        move(scene, Pose(1.9, 0.0, 0.0), 20.0, 20.0, 2.0, None, 0.0)


# ---- contact ------------------------------------------------------------------------------


def test_straight_contact_closed_form():
    scene = Scene("s", Pose(0.0, 0.0, 0.0), (Brick(0.6, 0.0, math.pi / 2),))
    gap = 0.6 - 0.0575 - 0.313
    r = move(scene, scene.robot, 100.0, 100.0, 4.0, None, 0.0)
    assert r.contact and r.contact_with == "bricks[0]"
    assert r.t_contact == pytest.approx(gap / 0.1, abs=CONTACT_TOL_M / 0.1 * 1.01)
    assert r.t_contact <= gap / 0.1
    assert r.pose == arc(scene.robot, 100.0, 100.0, r.t_contact)
    assert 0 <= gap - r.pose.x <= CONTACT_TOL_M * 1.0001
    # Pushing on: the robot stays; backing off: it moves freely.
    again = move(scene, r.pose, 100.0, 100.0, 2.0, None, 0.0)
    assert again.contact and again.pose.x == pytest.approx(r.pose.x, abs=2e-6)
    back = move(scene, r.pose, -100.0, -100.0, 2.0, None, 0.0)
    assert not back.contact and back.pose.x == pytest.approx(r.pose.x - 0.2)


def test_no_tunnelling_through_a_thin_brick():
    thin = Brick(1.0, 0.0, math.pi / 2, ON_END)  # 0.071 m deep
    scene = Scene("s", Pose(0.0, 0.0, 0.0), (thin,))
    r = move(scene, scene.robot, 5000.0, 5000.0, 2.0, None, 0.0)  # 10 m in one step
    assert r.contact and r.pose.x < 1.0 - 0.0355 - 0.313
    assert r.pose.x == pytest.approx(1.0 - 0.0355 - 0.313, abs=1e-5)
    # A fast spin next to a brick that the corners reach: stops at the first touch.
    scene = Scene("s", Pose(0.0, 0.0, 0.0), (Brick(0.0, 0.42, 0.0, ON_END),))
    r = move(scene, scene.robot, -3000.0, 3000.0, 2.0, None, 0.0)  # several turns
    assert r.contact and 0 < r.pose.heading < math.pi / 2


def test_border_contact():
    scene = Scene("s", Pose(0.0, 0.0, math.pi), border=Border(1.6, 1.1))
    r = move(scene, scene.robot, 100.0, 100.0, 20.0, None, 0.0)
    assert r.contact and r.contact_with == "border"
    corners = robot_polygon(r.pose)
    q = (corners[:, 0] / 1.6) ** 2 + (corners[:, 1] / 1.1) ** 2
    assert q.max() <= 1.0 and q.max() > 1 - 1e-5
    # a curve into the border, and a spin that swings the corners out
    r = move(scene, scene.robot, 100.0, 120.0, 20.0, None, 0.0)
    assert r.contact_with == "border" and overlap(scene, r.pose) is None
    tight = Scene("s", Pose(0.0, 0.0, 0.0), border=Border(0.5, 0.36))
    r = move(tight, tight.robot, -50.0, 50.0, 20.0, None, 0.0)
    assert r.contact_with == "border" and 0 < r.pose.heading < math.pi / 2


@st.composite
def contact_cases(draw):
    seed = draw(st.integers(0, 2**31))
    rng = np.random.default_rng(seed)
    bricks = []
    for k in range(6):
        b = Brick(
            float(rng.uniform(-1.2, 1.2)),
            float(rng.uniform(-0.8, 0.8)),
            float(rng.uniform(-3, 3)),
            list(NF_ORIENTATIONS.values())[k % 3],
        )
        polys = brick_polygons([*bricks, b])
        if not bricks or (penetration_depth(polys[-1][None], polys[:-1]) <= 0).all():
            bricks.append(b)
    scene = Scene("t", Pose(0.0, 0.0, 0.0), tuple(bricks), Border(1.6, 1.1))
    pose = Pose(*(float(v) for v in rng.uniform([-0.6, -0.4, -3], [0.6, 0.4, 3])))
    vl, vr = (float(v) for v in rng.uniform(-300, 300, 2))
    if draw(st.booleans()):
        vr = vl  # straight
    return scene, pose, vl, vr


@settings(max_examples=40, deadline=None)
@given(contact_cases())
def test_contact_against_dense_sampling(case):
    scene, pose, vl, vr = case
    if overlap(scene, pose) is not None:
        return
    dt = 4.0
    r = move(scene, pose, vl, vr, dt, None, 0.0)
    assert overlap(scene, r.pose) is None  # never inside anything after a step
    ts = np.linspace(0, dt, 801)
    first = next((t for t in ts if overlap(scene, arc(pose, vl, vr, t)) is not None), None)
    if not r.contact:
        assert first is None and r.pose == arc(pose, vl, vr, dt)
        return
    assert r.t_contact <= dt and r.pose == arc(pose, vl, vr, r.t_contact)
    if first is not None:
        assert r.t_contact <= first
    # it stopped because it touches what it names (within the tolerance)
    if r.contact_with == "border":
        corners = robot_polygon(r.pose)
        q = (corners[:, 0] / 1.6) ** 2 + (corners[:, 1] / 1.1) ** 2
        assert 1 - 4 * CONTACT_TOL_M <= q.max() <= 1.0
    else:
        k = int(r.contact_with[7:-1])
        poly = brick_polygons([scene.bricks[k]])[0]
        gap = float(polygon_distance(robot_polygon(r.pose), poly))
        assert 0 <= gap <= CONTACT_TOL_M * 1.0001
        assert float(penetration_depth(robot_polygon(r.pose), poly)) <= OVERLAP_TOL_M


def test_contact_time_is_the_first_touch_within_tolerance():
    """Bisection reference on a slanted brick hit by a curve (independent of the solver)."""
    scene = Scene("s", Pose(0.0, 0.0, 0.0), (Brick(0.75, 0.25, 0.4),))
    vl, vr = 80.0, 60.0
    r = move(scene, scene.robot, vl, vr, 10.0, None, 0.0)
    lo, hi = 0.0, 10.0
    for _ in range(80):
        mid = (lo + hi) / 2
        hit = (
            penetration_depth(
                robot_polygon(arc(scene.robot, vl, vr, mid)), brick_polygons(scene.bricks)[0]
            )
            > 0
        )
        lo, hi = (lo, mid) if hit else (mid, hi)
    speed = 0.07 + (20 / 588) * math.hypot(0.313, 0.2525)
    assert r.contact and hi - CONTACT_TOL_M / speed - 1e-9 <= r.t_contact <= hi


# ---- ground truth -------------------------------------------------------------------------


def test_distance_to_front_obstacle():
    scene = Scene(
        "s",
        Pose(0.0, 0.0, 0.0),
        (Brick(0.9, 0.0, math.pi / 2), Brick(0.6, 0.5, 0.0), Brick(0.7, -0.27, 0.0, ON_END)),
    )
    # the on-end brick at y = -0.27 reaches y = -0.2345: inside the 0.2525 half-width corridor
    assert distance_to_front_obstacle(scene, scene.robot) == pytest.approx(0.7 - 0.0575 - 0.313)
    assert distance_to_front_obstacle(scene, Pose(0.0, 0.0, math.pi)) == math.inf
    assert brick_clearance(scene, scene.robot) == pytest.approx(math.hypot(0.167, 0.19))


def test_sector_distances():
    scene = Scene("s", Pose(0.0, 0.0, 0.0), (Brick(0.6, 0.0, math.pi / 2), Brick(0.5, 0.5, 0.0)))
    left, front, right = sector_distances(scene, scene.robot)
    assert front == pytest.approx(0.6 - 0.0575)
    assert left == pytest.approx(math.hypot(0.38, 0.4425))  # the corner at 49 deg
    assert right == math.inf
    # turning the robot by 180 deg mirrors nothing into view ahead
    assert np.isinf(sector_distances(scene, Pose(0.0, 0.0, math.pi))).all()
