import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from anticipation.errors import ConfigError
from anticipation.world.head import (
    CAMERA_OFFSET_M,
    CupMotion,
    HeadCamera,
    HeadServo,
    HeadWorld,
    Sheet,
    denormalise_joints,
    home_cup_position,
    normalise_joints,
)

CAM = HeadCamera()
FX = 320 / math.tan(math.radians(60.9 / 2))
FY = 240 / math.tan(math.radians(47.6 / 2))


def test_projection_hand_computed_points_at_home():
    o = CAMERA_OFFSET_M
    pts = np.array(
        [
            o + [1.0, 0.0, 0.0],  # straight ahead: image centre
            o + [1.0, math.tan(math.radians(30.45)), 0.0],  # left edge of the field of view
            o + [1.0, 0.0, -math.tan(math.radians(23.8))],  # bottom edge
            o + [2.0, -0.2, 0.1],  # right of and above the axis
        ]
    )
    uv = CAM.project(pts, np.zeros(2))
    np.testing.assert_allclose(uv[0], [320, 240], atol=1e-9)
    np.testing.assert_allclose(uv[1], [0, 240], atol=1e-9)
    np.testing.assert_allclose(uv[2], [320, 480], atol=1e-9)
    np.testing.assert_allclose(uv[3], [320 + FX * 0.1, 240 - FY * 0.05], atol=1e-9)
    assert np.all(np.isnan(CAM.project(o[None] - [0.5, 0, 0], np.zeros(2))))


def test_projection_with_yaw_and_pitch():
    # yaw +90 deg (turned left): camera at (0, 0.0587, 0.0636), looking along +y
    p = np.array([[0.0, 0.0587 + 1.0, 0.0636]])
    np.testing.assert_allclose(CAM.project(p, np.array([math.pi / 2, 0.0]))[0], [320, 240])
    # pitch +30 deg looks down; camera at Ry(30 deg) @ offset, axis (cos 30, 0, -sin 30)
    a = math.radians(30)
    cam = np.array(
        [
            0.0587 * math.cos(a) + 0.0636 * math.sin(a),
            0.0,
            -0.0587 * math.sin(a) + 0.0636 * math.cos(a),
        ]
    )
    p = cam + 0.8 * np.array([math.cos(a), 0.0, -math.sin(a)])
    np.testing.assert_allclose(CAM.project(p[None], np.array([0.0, a]))[0], [320, 240], atol=1e-9)
    # the same point seen with the head level is lower in the image (larger row)
    assert CAM.project(p[None], np.zeros(2))[0, 1] > 240


@settings(max_examples=30, deadline=None)
@given(
    st.floats(0.05, 0.95),
    st.floats(0.05, 0.95),
    st.floats(0.2, 2.0),
    st.floats(-1.0, 1.0),
    st.floats(-0.6, 0.5),
)
def test_point_at_inverts_projection(x, y, d, yaw, pitch):
    q = np.array([yaw, pitch])
    p = CAM.point_at(np.array([x, y]), d, q)
    np.testing.assert_allclose(CAM.project_normalised(p[None], q)[0], [x, y], atol=1e-9)


def test_joint_normalisation():
    np.testing.assert_allclose(
        normalise_joints([math.radians(-119.5), math.radians(-38.5)]), [0, 0]
    )
    np.testing.assert_allclose(normalise_joints([math.radians(119.5), math.radians(29.5)]), [1, 1])
    q = np.array([0.3, -0.2])
    np.testing.assert_allclose(denormalise_joints(normalise_joints(q)), q)


def test_servo_speed_is_limited():
    servo = HeadServo(fraction_max_speed=0.15)
    q = np.zeros(2)
    q1 = servo.advance(q, np.array([1.0, -0.5]), 1 / 7)
    # saturated: moved exactly v_max * dt
    np.testing.assert_allclose(np.abs(q1), servo.v_max / 7)
    # a small command is nearly reached within one sample (first-order lag)
    q2 = servo.advance(q, np.array([0.02, 0.0]), 1 / 7)
    assert 0.018 < q2[0] < 0.02
    with pytest.raises(ConfigError, match="fraction_max_speed"):
        HeadServo(fraction_max_speed=2.0)


def test_world_sees_the_cup_centred_at_home_and_sheet_hides_it():
    w = HeadWorld(motion=CupMotion.static(home_cup_position()), seed=0)
    np.testing.assert_allclose(w.ground_truth()["cup_image"], [0.5, 0.5], atol=1e-12)
    img = w.observe()
    assert img.shape == (120, 160, 3) and img.dtype == np.uint8
    hidden = HeadWorld(sheet=Sheet(center=(0.3, 0.0, 0.0636)), seed=0)
    assert hidden.ground_truth()["occluded"]
    w.command(normalise_joints([0.2, 0.0]))
    for _ in range(10):
        w.step()
    assert w.ground_truth()["cup_image"][0] > 0.5  # turned left: the cup moves right


def test_cup_motion_jumps():
    targets = np.array([[0.5, 0, 0], [0.5, 0.2, 0], [0.5, -0.1, 0.1]])
    m = CupMotion.jumps(targets, hold_s=1.0, jump_s=0.2)
    np.testing.assert_allclose(m.position(0.5), targets[0])
    np.testing.assert_allclose(m.position(1.1), (targets[0] + targets[1]) / 2)
    np.testing.assert_allclose(m.position(2.0), targets[1])
    np.testing.assert_allclose(m.position(99.0), targets[2])
