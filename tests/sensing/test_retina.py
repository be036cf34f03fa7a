from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from anticipation.errors import ConfigError
from anticipation.sensing.retina import Retina, frontal_sectors, frontal_sectors_batch
from anticipation.world.omnicam import OmniCamera
from anticipation.world.scene import NF_ORIENTATIONS, Brick, Pose, Scene


@pytest.fixture(scope="module")
def cam() -> OmniCamera:
    return OmniCamera(noise_std=0.0)


@pytest.fixture(scope="module")
def retina(cam) -> Retina:
    return Retina(cam)


_RET70 = Retina(OmniCamera(image_size=200, body=()), max_radius_px=70.0)


@settings(max_examples=50, deadline=None)
@given(r=st.floats(0.5, 80.0), phi=st.floats(-math.pi, math.pi))
def test_radial_law_is_r_squared_and_invertible(r, phi):
    ret = _RET70
    u0, v0 = ret.camera.center_px
    uv = np.array([[u0 + r * math.cos(phi), v0 + r * math.sin(phi)]])
    rc = ret.to_retina(uv)[0]
    c = (ret.size - 1) / 2
    big_r = math.hypot(rc[0] - c, rc[1] - c)
    assert big_r == pytest.approx(20.0 * (r / 70.0) ** 2, rel=1e-9)
    # same direction: column follows u, row follows v
    phi_out = math.atan2(rc[0] - c, rc[1] - c)
    assert abs(math.remainder(phi_out - phi, 2 * math.pi)) < 1e-7
    np.testing.assert_allclose(ret.from_retina(rc[None]), uv, atol=1e-9)


def test_exponent_is_a_parameter():
    cam = OmniCamera(image_size=100, body=())
    lin = Retina(cam, exponent=1.0, max_radius_px=40.0)
    u0, v0 = cam.center_px
    rc = lin.to_retina(np.array([[u0 + 10.0, v0]]))[0]
    assert rc[1] - 19.5 == pytest.approx(20.0 * 10.0 / 40.0)


def _ring_image(cam: OmniCamera, r0: float, width: float = 1.5) -> np.ndarray:
    h, w = cam.image_size
    u0, v0 = cam.center_px
    vv, uu = np.mgrid[0:h, 0:w]
    ring = np.abs(np.hypot(uu - u0, vv - v0) - r0) < width
    img = np.full((h, w, 3), 120, dtype=np.uint8)
    img[ring] = (220, 20, 20)
    return img


@pytest.mark.parametrize("r0", [25.0, 40.0, 55.0])
def test_process_places_a_ring_at_the_squared_radius(retina, r0):
    out = retina.process(_ring_image(retina.camera, r0))
    assert out.shape == (40, 40) and out.dtype == np.float32
    assert out.min() >= 0.0 and out.max() <= 1.0
    rr, cc = np.mgrid[0:40, 0:40]
    rad = np.hypot(rr - 19.5, cc - 19.5)
    expected = 20.0 * (r0 / retina.max_radius_px) ** 2
    peak = (rad * out).sum() / out.sum()
    assert peak == pytest.approx(expected, abs=0.6)
    assert out.max() > 0.5


def test_grey_and_blue_are_white_red_is_black(retina):
    h, w = retina.camera.image_size
    grey = np.full((h, w, 3), 128, np.uint8)
    assert retina.process(grey).max() == 0.0
    blue = np.zeros((h, w, 3), np.uint8)
    blue[..., 2] = 255
    assert retina.process(blue).max() == 0.0  # negative red contrast clips to 0
    red = np.zeros((h, w, 3), np.uint8)
    red[..., 0] = 255
    out = retina.process(red)
    assert out[20, 20] == 1.0 and out.max() == 1.0


def test_robot_center_is_behind_the_image_centre(retina, cam):
    row, col = retina.robot_center
    assert col == pytest.approx(19.5)
    assert row > 19.5  # the rotation axis is 0.12 m behind the camera: down in the image
    expected = retina.to_retina(np.array([cam.robot_center_px]))[0]
    assert (row, col) == pytest.approx(tuple(expected))


def test_frontal_sectors_geometry_and_mirror_reversal():
    img = np.zeros((40, 40), np.float32)
    center = (25.0, 20.0)
    img[15, 20] = 1.0  # straight ahead (up), 10 px
    img[18, 27] = 1.0  # image right of up at 45 deg: the robot's LEFT, 9.9 px
    d = frontal_sectors(img, center)
    assert d[1] == pytest.approx(10.0)
    assert d[0] == pytest.approx(math.hypot(7, 7))
    # right sector empty: its farthest pixel
    assert d[2] > 20.0
    img2 = np.zeros((40, 40), np.float32)
    img2[18, 13] = 1.0  # image left of up: the robot's RIGHT
    d2 = frontal_sectors(img2, center)
    assert d2[2] == pytest.approx(math.hypot(7, 7)) and d2[0] > 20.0 and d2[1] > 20.0


def test_frontal_sectors_threshold_and_behind_ignored():
    img = np.zeros((40, 40), np.float32)
    center = (20.0, 20.0)
    img[30, 20] = 1.0  # behind
    img[12, 20] = 0.4  # ahead, below threshold
    free = frontal_sectors(img, center)
    assert (free > 20.0).all()
    assert frontal_sectors(img, center, threshold=0.3)[1] == pytest.approx(8.0)


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_batch_numpy_torch_and_single_agree(seed):
    rng = np.random.default_rng(seed)
    imgs = (rng.random((6, 40, 40)) > 0.97).astype(np.float32)
    center = (20.25, 19.5)
    batch = frontal_sectors_batch(imgs, center)
    single = np.stack([frontal_sectors(i, center) for i in imgs])
    tb = frontal_sectors_batch(torch.from_numpy(imgs), center)
    assert batch.shape == (6, 3) and isinstance(tb, torch.Tensor)
    np.testing.assert_allclose(batch, single)
    np.testing.assert_allclose(tb.numpy(), batch, rtol=1e-6)


def test_rendered_brick_on_the_robots_left_reads_in_the_left_sector(cam, retina):
    pose = Pose(0.0, 0.0, 0.0)
    b = math.radians(36.0)  # the middle of the left sector
    brick = Brick(
        0.12 + 0.55 * math.cos(b), 0.55 * math.sin(b), b + math.pi / 2, NF_ORIENTATIONS["on_edge"]
    )
    img = retina.process(cam.render(Scene("l", pose, (brick,)), pose, np.random.default_rng(0)))
    left, front, right = retina.frontal_sectors(img)
    assert left < 15.0 and right > 20.0


def test_bad_parameters():
    with pytest.raises(ConfigError, match="'size' = 2; allowed: an int in"):
        Retina(size=2)
    with pytest.raises(ConfigError, match="'exponent' = 0.0 is out of range"):
        Retina(exponent=0.0)
    with pytest.raises(ConfigError, match=r"image shape \(10, 10, 3\)"):
        Retina().process(np.zeros((10, 10, 3), np.uint8))
    with pytest.raises(ConfigError, match=r"images shape \(40, 40\); allowed: \(B, H, W\)"):
        frontal_sectors_batch(np.zeros((40, 40)), (20, 20))


def test_center_outside_the_image_is_refused():
    with pytest.raises(ConfigError, match="leaves a sector without pixels"):
        frontal_sectors(np.zeros((40, 40)), (-30.0, 20.0))


def test_a_user_camera_described_by_size_and_centres():
    # a 300 x 400 frame of another camera: mirror axis at (210, 140), robot centre 8 px below
    ret = Retina(
        image_size=(300, 400),
        center_px=(210.0, 140.0),
        robot_center_px=(210.0, 148.0),
        max_radius_px=90.0,
    )
    row, col = ret.robot_center
    assert col == pytest.approx(19.5) and row == pytest.approx(19.5 + 20.0 * (8 / 90.0) ** 2)
    img = np.full((300, 400, 3), 100, np.uint8)
    img[140 - 62 : 140 - 58, 205:216] = (230, 20, 20)  # a red bar 60 px ahead of the axis
    out = ret.process(img)
    rows = np.nonzero(out.max(axis=1) > 0.5)[0]
    assert rows.size and abs(19.5 - rows.mean() - 20.0 * (60 / 90.0) ** 2) < 1.0
    with pytest.raises(ConfigError, match=r"'image_size' = \(0, 5\); allowed: two ints >= 1"):
        Retina(image_size=(0, 5))
