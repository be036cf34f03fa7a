from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from anticipation.errors import ConfigError
from anticipation.world.omnicam import OmniCamera, mirror_parameters
from anticipation.world.robot import PIONEER_LENGTH
from anticipation.world.scene import NF_ORIENTATIONS, Border, Brick, Pose, Scene


@pytest.fixture(scope="module")
def cam() -> OmniCamera:
    return OmniCamera(noise_std=0.0)


def _reflect_radius(a: float, b: float, f: float, theta: float) -> float:
    """Image radius of a world direction at ``theta`` from straight down, by explicit reflection.

    Independent reference: intersect the ray towards the inner focus with the hyperbola's upper
    sheet and image that mirror point with a pinhole of focal ``f`` at the outer focus.
    """
    c = math.hypot(a, b)
    d_rho, d_z = math.sin(theta), -math.cos(theta)
    qa = d_z**2 / a**2 - d_rho**2 / b**2
    qb = 2 * c * d_z / a**2
    qc = c * c / a**2 - 1
    roots = np.roots([qa, qb, qc])
    roots = [r.real for r in roots if abs(r.imag) < 1e-12 and r.real > 0 and r.real * d_z + c > 0]
    s = min(roots)
    rho, z = s * d_rho, s * d_z
    return f * rho / (z + 2 * c)


@settings(max_examples=40, deadline=None)
@given(
    a=st.floats(10.0, 40.0),
    b=st.floats(10.0, 50.0),
    theta_deg=st.floats(2.0, 110.0),
)
def test_unified_model_matches_explicit_mirror_reflection(a, b, theta_deg):
    xi, eta = mirror_parameters(a, b)
    theta = math.radians(theta_deg)
    ecc = math.hypot(a, b) / a
    assume(math.cos(theta) > -1.0 / ecc + 0.01)  # above the asymptote the mirror is never hit
    expected = _reflect_radius(a, b, 100.0, theta)
    got = 100.0 * eta * math.sin(theta) / (xi + math.cos(theta))
    assert got == pytest.approx(expected, rel=1e-9, abs=1e-9)


def test_default_mirror_parameters():
    xi, eta = mirror_parameters(21.57, 32.49)
    e = math.hypot(21.57, 32.49) / 21.57
    assert xi == pytest.approx(2 * e / (1 + e * e))
    assert 0.84 < xi < 0.85 and 0.53 < eta < 0.54


@settings(max_examples=30, deadline=None)
@given(theta_deg=st.floats(0.5, 100.0))
def test_radius_and_theta_are_inverse(theta_deg):
    cam = OmniCamera(image_size=32, body=(), noise_std=0.0)
    th = math.radians(theta_deg)
    assert float(cam.theta_of_radius(cam.radius_px(th))) == pytest.approx(th, abs=1e-9)


def test_project_orientation_is_mirror_reversed(cam):
    pose = Pose(1.0, 2.0, math.radians(60))
    c, s = math.cos(pose.heading), math.sin(pose.heading)
    vp = cam.viewpoint(pose)
    ahead = vp + np.array([c, s, 0.0]) * 0.5 - np.array([0, 0, vp[2]])
    left = vp + np.array([-s, c, 0.0]) * 0.5 - np.array([0, 0, vp[2]])
    uv = cam.project(np.stack([ahead, left]), pose)
    u0, v0 = cam.center_px
    assert uv[0, 0] == pytest.approx(u0) and uv[0, 1] < v0  # forward is up
    assert uv[1, 1] == pytest.approx(v0) and uv[1, 0] > u0  # robot's left is image right
    expected_r = float(cam.radius_px(math.atan2(0.5, cam.height_m)))
    assert v0 - uv[0, 1] == pytest.approx(expected_r)


def _red_mask(img: np.ndarray) -> np.ndarray:
    x = img.astype(float)
    return x[..., 0] - (x[..., 1] + x[..., 2]) / 2 > 20


@pytest.mark.parametrize("bearing_deg", [-120.0, -60.0, 0.0, 35.0, 90.0, 140.0])
def test_brick_appears_at_predicted_azimuth_and_radius(cam, bearing_deg):
    size = NF_ORIENTATIONS["on_edge"]
    dist = 0.75  # from the rotation axis to the brick centre (m)
    pose = Pose(0.2, -0.1, math.radians(20))
    world_bearing = pose.heading + math.radians(bearing_deg)
    bx = pose.x + dist * math.cos(world_bearing)
    by = pose.y + dist * math.sin(world_bearing)
    brick = Brick(bx, by, world_bearing + math.pi / 2, size)  # long side facing the robot
    img = cam.render(Scene("one", pose, (brick,)), pose, np.random.default_rng(0))
    mask = _red_mask(img)
    assert mask.sum() > 30
    rows, cols = np.nonzero(mask)
    u0, v0 = cam.center_px
    # predicted: the brick centre's image azimuth, and the nearest image radius of its base
    centre_uv = cam.project(np.array([[bx, by, size[2] / 2]]), pose)[0]
    az_pred = math.atan2(centre_uv[1] - v0, centre_uv[0] - u0)
    az = np.arctan2(rows - v0, cols - u0)
    az_mean = math.atan2(np.sin(az).mean(), np.cos(az).mean())
    assert abs(math.remainder(az_mean - az_pred, 2 * math.pi)) < math.radians(2.0)
    corners = np.array(brick.corners())
    edge = np.concatenate([np.linspace(corners[i], corners[(i + 1) % 4], 50) for i in range(4)])
    base = np.column_stack([edge, np.zeros(len(edge))])
    r_pred = np.hypot(*(cam.project(base, pose) - [u0, v0]).T).min()
    r_img = np.hypot(rows - v0, cols - u0).min()
    assert r_img == pytest.approx(r_pred, abs=1.0)


def test_symmetric_scene_gives_mirror_symmetric_image(cam):
    pose = Pose(0.0, 0.0, 0.0)
    bricks = []
    for x, y, yaw in ((0.7, 0.3, 0.4), (-0.2, 0.6, 1.2), (0.5, 0.0, math.pi / 2)):
        bricks.append(Brick(x, y, yaw, NF_ORIENTATIONS["on_edge"]))
        if y != 0.0:
            bricks.append(Brick(x, -y, -yaw, NF_ORIENTATIONS["on_edge"]))
    scene = Scene("sym", pose, tuple(bricks), Border(1.6, 1.1))
    mask = _red_mask(cam.render(scene, pose, np.random.default_rng(0)))
    assert mask.sum() > 200
    np.testing.assert_array_equal(mask, mask[:, ::-1])


def test_obstacle_close_behind_is_hidden_by_the_body(cam):
    # P2 §2.3: obstacles close to the rear are occluded by the robot; in front they are seen.
    pose = Pose(0.0, 0.0, 0.0)
    size = NF_ORIENTATIONS["lying"]
    gap = 0.05 + size[1] / 2
    behind = Brick(-(PIONEER_LENGTH / 2 + gap), 0.0, math.pi / 2, size)
    ahead = Brick(PIONEER_LENGTH / 2 + gap, 0.0, math.pi / 2, size)
    rng = np.random.default_rng(0)
    assert _red_mask(cam.render(Scene("b", pose, (behind,)), pose, rng)).sum() == 0
    assert _red_mask(cam.render(Scene("a", pose, (ahead,)), pose, rng)).sum() > 20


def test_render_shape_dtype_determinism_and_noise():
    cam = OmniCamera()
    scene = Scene("s", Pose(0, 0, 0), (Brick(0.6, 0.1, 0.3),), Border(1.6, 1.1))
    a = cam.render(scene, scene.robot, np.random.default_rng(7))
    b = cam.render(scene, scene.robot, np.random.default_rng(7))
    c = cam.render(scene, scene.robot, np.random.default_rng(8))
    assert a.shape == (*cam.image_size, 3) and a.dtype == np.uint8
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    quiet = OmniCamera(noise_std=0.0).render(scene, scene.robot, np.random.default_rng(7))
    diff = a.astype(float) - quiet
    assert 2.0 < diff[cam._disc].std() < 4.0  # about the 3 grey levels of sensor noise
    assert (a[~cam._disc] == 0).all()  # outside the mirror: black


def test_bricks_not_one_flat_colour(cam):
    pose = Pose(0, 0, 0)
    scene = Scene("s", pose, (Brick(0.6, 0.0, 0.5, NF_ORIENTATIONS["on_end"]), Brick(0.0, 0.6, 0)))
    img = cam.render(scene, pose, np.random.default_rng(0))
    red = img[_red_mask(img)].astype(float)
    assert red[:, 0].std() > 5.0  # shading and per-brick tint


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"focal_px": -1.0}, "'focal_px' = -1.0 is out of range; allowed: [1, 100000] px"),
        ({"height_m": float("nan")}, "'height_m' = nan is not a finite number"),
        ({"max_view_deg": 170.0}, "'max_view_deg' = 170.0 is out of range"),
        ({"image_size": 8}, "'image_size' = 8; allowed: an int >= 16 (px)"),
    ],
)
def test_bad_parameters(kwargs, message):
    with pytest.raises(ConfigError, match=__import__("re").escape(message)):
        OmniCamera(**kwargs)


def _occluded(cam: OmniCamera, scene: Scene, pose: Pose, point: np.ndarray, skip: int) -> bool:
    """Whether another brick (or the robot's body) blocks the line of sight to ``point``."""
    from anticipation.world.omnicam import _slab

    o = cam.viewpoint(pose)
    d = point - o
    dist = np.linalg.norm(d)
    d = d / dist
    for k, b in enumerate(scene.bricks):
        if k == skip:
            continue
        cy, sy = math.cos(b.yaw), math.sin(b.yaw)
        rel = o - np.array([b.x, b.y, 0.0])
        ol = np.array([cy * rel[0] + sy * rel[1], -sy * rel[0] + cy * rel[1], o[2]])
        dl = np.array([[cy * d[0] + sy * d[1], -sy * d[0] + cy * d[1], d[2]]])
        lo = np.array([-b.size[0] / 2, -b.size[1] / 2, 0.0])
        t, _, _ = _slab(ol, dl, lo, (b.size[0] / 2, b.size[1] / 2, b.size[2]))
        if t[0] < dist - 1e-6:
            return True
    return False


def test_every_shipped_scene_shows_its_bricks_where_the_file_says(cam):
    from anticipation.world.scene import load_scene, shipped_scene_paths

    paths = shipped_scene_paths()
    if not paths:
        pytest.skip("no shipped scenes yet")
    checked = 0
    for path in paths:
        scene = load_scene(path)
        pose = scene.robot
        mask = _red_mask(cam.render(scene, pose, np.random.default_rng(0)))
        for k, b in enumerate(scene.bricks):
            top = np.array([b.x, b.y, b.size[2]])  # the top face's centre
            uv = cam.project(top[None], pose)
            if not cam.visible(uv)[0] or _occluded(cam, scene, pose, top, k):
                continue
            j, i = np.rint(uv[0]).astype(int)
            assert mask[i - 1 : i + 2, j - 1 : j + 2].any(), f"{path.name}: bricks[{k}] missing"
            checked += 1
    assert checked > 100


def test_bad_body_and_texture_seed():
    with pytest.raises(ConfigError, match=r"'body\[0\]' = 'deck'; allowed: a BodyBox"):
        OmniCamera(body=("deck",))
    with pytest.raises(ConfigError, match="'texture_seed' = 1.5; allowed: an int"):
        OmniCamera(texture_seed=1.5)


def test_border_is_visible_where_it_projects(cam):
    pose = Pose(0.2, 0.1, 0.4)
    bare = Scene("bare", pose, ())
    fenced = Scene("fenced", pose, (), Border(1.6, 1.1))
    rng = np.random.default_rng(0)
    diff = np.abs(cam.render(fenced, pose, rng).astype(int) - cam.render(bare, pose, rng)).sum(-1)
    phi = np.linspace(0, 2 * np.pi, 90, endpoint=False)
    ring = np.stack([1.6 * np.cos(phi), 1.1 * np.sin(phi), np.full_like(phi, 0.03)], 1)
    uv = cam.project(ring, pose)
    seen = cam.visible(uv)
    assert seen.sum() > 45
    j, i = np.rint(uv[seen]).astype(int).T
    assert (diff[i, j] > 30).all()


def test_floor_texture_is_fixed_to_the_world():
    cam = OmniCamera(noise_std=0.0)
    ix = np.arange(cam._texture.shape[1])
    cam._texture = (
        np.where(ix < cam._texture.shape[1] // 2, 1.0, -1.0)[None, :]
        .repeat(cam._texture.shape[0], 0)
        .astype(np.float32)
    )  # bright for world x in [0, 2.56) m, dark just below 0
    for pose in (Pose(-0.6, 0.0, 0.0), Pose(-0.3, 0.5, math.radians(70)), Pose(0.2, -0.4, 3.0)):
        img = cam.render(Scene("floor", pose, ()), pose, np.random.default_rng(0)).astype(float)
        ring = [
            (pose.x + r * math.cos(a), pose.y + r * math.sin(a))
            for r in (0.8, 1.0, 1.2)
            for a in np.linspace(0, 2 * math.pi, 24, endpoint=False)
        ]
        pts = np.array([(x, y, 0.0) for x, y in ring if abs(x) > 0.03 and abs(x) < 2.5])
        uv = cam.project(pts, pose)
        seen = cam.visible(uv)
        j, i = np.rint(uv[seen]).astype(int).T
        grey = img[i, j, 0]
        bright = pts[seen, 0] > 0
        assert bright.any() and (~bright).any()
        assert (grey[bright] > 135).all() and (grey[~bright] < 120).all()
