from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from anticipation.errors import ConfigError
from anticipation.sensing.sectors import N_SECTORS, SectorSensor, binomial_kernel
from anticipation.world.omnicam import OmniCamera
from anticipation.world.scene import Pose, p2_circle_scene


@pytest.fixture(scope="module")
def sensor() -> SectorSensor:
    return SectorSensor(OmniCamera(noise_std=0.0))


def _blob_image(sensor: SectorSensor, bearing_deg: float, dist: float) -> np.ndarray:
    """A grey image with a 5 x 5 red square whose nearest pixel centre is at ``dist``."""
    h, w = sensor.camera.image_size
    img = np.full((h, w, 3), 100, np.uint8)
    row0, col0 = sensor.robot_center
    b = math.radians(bearing_deg)
    # the nearest point of the square is at dist along the bearing; square extends outward
    rr, cc = np.mgrid[0:h, 0:w]
    fwd, left = row0 - rr, cc - col0
    along = fwd * math.cos(b) + left * math.sin(b)
    across = -fwd * math.sin(b) + left * math.cos(b)
    square = (along >= dist) & (along <= dist + 6) & (np.abs(across) <= 3)
    img[square] = (230, 30, 30)
    return img, square


@settings(max_examples=25, deadline=None)
@given(k=st.integers(0, N_SECTORS - 1), dist=st.floats(20.0, 90.0), jitter=st.floats(-6, 6))
def test_synthetic_blob_is_measured_in_its_sector(sensor, k, dist, jitter):
    bearing = -36.0 * k + jitter  # sector k centred on -36 k deg (clockwise); the square
    # (7 px wide, nearest side at >= 20 px) then stays inside the sector's +-18 deg
    img, square = _blob_image(sensor, bearing, dist)
    out = sensor.process(img)
    assert out.shape == (N_SECTORS,) and out.dtype == np.float32
    # reference: the nearest thresholded pixel, computed independently from the square
    rows, cols = np.nonzero(square)
    row0, col0 = sensor.robot_center
    nearest = np.hypot(rows - row0, cols - col0).min()
    assert out[k] == pytest.approx(nearest, abs=1.5)  # smoothing may add or take a pixel
    others = np.delete(out, k)
    assert (others > nearest + 5).all()


def test_sector_numbering_is_clockwise_with_right_on_image_left(sensor):
    img, _ = _blob_image(sensor, -72.0, 40.0)  # front right
    out = sensor.process(img)
    assert np.argmin(out) == 2  # sector 2 = -54 deg .. -90 deg
    row0, col0 = sensor.robot_center
    r, c = round(row0), round(col0)
    assert sensor.sector_of_pixel[r - 12, c - 40] == 2  # image left and a bit up
    assert sensor.sector_of_pixel[r + 12, c - 40] == 3  # image left and a bit down
    assert sensor.sector_of_pixel[r - 40, c] == 0  # image up = front
    assert sensor.sector_of_pixel[r + 40, c] == 5  # back
    assert sensor.sector_of_pixel[r + 30, c - 22] == 4  # back right (P2 §3.2)
    assert sensor.sector_of_pixel[r - 12, c + 40] == 8  # front left


def test_binomial_kernel():
    np.testing.assert_allclose(binomial_kernel(2), [0.25, 0.5, 0.25])
    np.testing.assert_allclose(binomial_kernel(4), np.array([1, 4, 6, 4, 1]) / 16)
    assert binomial_kernel(0).tolist() == [1.0]


def test_smoothing_removes_a_single_noisy_red_pixel(sensor):
    h, w = sensor.camera.image_size
    img = np.full((h, w, 3), 100, np.uint8)
    img[60, 60] = (255, 0, 0)  # contrast 255 -> 64 after 3x3 binomial smoothing: > 50
    assert sensor.obstacle_mask(img).sum() == 1
    img[60, 60] = (200, 40, 40)  # contrast 160 -> 40: removed
    assert sensor.obstacle_mask(img).sum() == 0
    raw = SectorSensor(sensor.camera, binomial_order=0)
    assert raw.obstacle_mask(img).sum() == 1


def test_p2_circle_at_centre_reads_in_p2s_range():
    cam = OmniCamera()
    sensor = SectorSensor(cam)
    scene = p2_circle_scene()
    rng = np.random.default_rng(0)
    centre = sensor.process(cam.render(scene, Pose(0, 0, 0), rng))
    assert (centre > 45.0).all() and (centre < 72.0).all()
    fwd = sensor.process(cam.render(scene, Pose(0.25, 0, 0), rng))
    assert fwd[0] < centre[0] - 5 and fwd[5] > centre[5] + 3


def test_bad_parameters():
    with pytest.raises(ConfigError, match=r"'threshold' = 300.0; allowed: a number in \[0, 255\)"):
        SectorSensor(threshold=300.0)
    with pytest.raises(ConfigError, match="'binomial_order' = -1; allowed: an int in"):
        SectorSensor(binomial_order=-1)
    with pytest.raises(ConfigError, match=r"image shape \(5, 5, 3\)"):
        SectorSensor().process(np.zeros((5, 5, 3), np.uint8))


def test_a_user_camera_described_by_size_and_centre():
    sensor = SectorSensor(image_size=(100, 120), robot_center_px=(60.0, 50.0))
    img = np.full((100, 120, 3), 90, np.uint8)
    img[40:43, 60 - 30 : 60 - 25] = (240, 10, 10)  # image left, a little up: front right
    out = sensor.process(img)
    assert np.argmin(out) == 2 and out[2] == pytest.approx(math.hypot(9, 25), abs=1.5)
    with pytest.raises(ConfigError, match="'visible' has bool"):
        SectorSensor(image_size=(100, 120), visible=np.ones((5, 5), bool))


# ------------------------------------------------------------------ P2's camera
def _clearance(polys: np.ndarray, x: float, y: float, h: float) -> float:
    """Smallest distance (m) from the robot's footprint at (x, y, h) to the bricks."""
    from anticipation.world.robot import PIONEER_LENGTH, PIONEER_WIDTH
    from anticipation.world.scene import polygon_distance

    hl, hw = PIONEER_LENGTH / 2, PIONEER_WIDTH / 2
    body = np.array([[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]])
    c, s = math.cos(h), math.sin(h)
    fp = body @ np.array([[c, s], [-s, c]]) + [x, y]
    return float(polygon_distance(fp[None], polys).min())


@pytest.fixture(scope="module")
def p2_noiseless() -> SectorSensor:
    from anticipation.sensing.sectors import P2_CAMERA_PARAMS

    return SectorSensor(OmniCamera(noise_std=0.0, **P2_CAMERA_PARAMS))


def test_p2_camera_is_the_default_camera_raised_and_the_default_is_unchanged():
    from anticipation.camera import OmniGeometry
    from anticipation.sensing.sectors import P2_CAMERA_PARAMS, p2_geometry, p2_sensor
    from anticipation.world.omnicam import p2_camera

    cam, default = p2_camera(), OmniCamera()
    assert default.height_m == 0.40 and default.focal_px == 150.0  # P1's camera untouched
    diff = {k for k, v in cam.params().items() if default.params()[k] != v}
    assert diff == set(P2_CAMERA_PARAMS) | {"gamma_px"}
    assert cam.offset_m == 0.12  # P2 §2.1
    # perception reads only the geometry, and it is the rendering camera's own
    assert p2_sensor().camera.geometry_params() == cam.geometry_params()
    assert p2_geometry().geometry_params() == cam.geometry_params()
    assert OmniGeometry().geometry_params() == default.geometry_params()
    assert type(p2_sensor().camera) is OmniGeometry


def test_p2_every_sector_attains_the_goal_range_away_from_the_bricks(p2_noiseless):
    """P2 §3.2: "it was physically possible for each sector to attain these values" [50, 65].

    Random collision-free poses in the circle; admissible are those where no sector is below
    the protocols' too-close thresholds (where the exploration goes and the planner's proximity
    penalty is zero). In each sector the admissible values reach below 50 and above 65 px.
    """
    from anticipation.experiments.p2._pipeline import circle_scene, too_close_px
    from anticipation.world.scene import brick_polygons

    scene = circle_scene()
    polys = brick_polygons(scene.bricks)
    cam, thr = p2_noiseless.camera, too_close_px()
    rng = np.random.default_rng(1)
    vals = []
    while len(vals) < 150:
        r, a = 0.62 * math.sqrt(rng.uniform()), rng.uniform(0, 2 * math.pi)
        x, y, h = r * math.cos(a), r * math.sin(a), rng.uniform(-math.pi, math.pi)
        if _clearance(polys, x, y, h) <= 0.0:
            continue
        vals.append(p2_noiseless.process(cam.render(scene, Pose(x, y, h), None)))
    vals = np.array(vals)
    adm = vals[(vals >= thr).all(axis=1)]
    assert len(adm) > 50
    assert (adm.min(axis=0) < 50.0).all() and (adm.max(axis=0) > 66.0).all()


@pytest.mark.parametrize("sector", [0, 2, 3, 7, 8])
def test_p2_front_and_side_sectors_see_a_brick_down_to_contact(p2_noiseless, sector):
    """The robot driven at a brick that lies in ``sector``: the value falls with the clearance.

    With P1's default camera the body hid the bottom of bricks up to 0.3 m beside the robot and
    the side sectors read 44.5 px anywhere from 0.1 to 0.3 m; a too-close rule was blind there.
    """
    from anticipation.experiments.p2._pipeline import circle_scene, too_close_px
    from anticipation.world.scene import brick_polygons

    scene = circle_scene()
    polys = brick_polygons(scene.bricks[:1])  # the brick on +x
    heading = math.radians(36.0 * sector)  # puts that brick at the sector's centre bearing
    cam = p2_noiseless.camera
    out = []
    for d in (0.3, 0.2, 0.15, 0.1, 0.05):
        lo, hi = 0.0, 0.9
        for _ in range(40):  # the axis position on the x axis with clearance d
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if _clearance(polys, mid, 0.0, heading) > d else (lo, mid)
        out.append(p2_noiseless.process(cam.render(scene, Pose(lo, 0.0, heading), None))[sector])
    assert np.all(np.diff(out) < -1.0), out
    # the protocols' too-close threshold (the planner's proximity penalty) is passed before contact
    assert out[0] < 50.0 and out[-1] < too_close_px()[sector] - 5.0
