"""The camera geometry perception reads: the same projection as the simulated camera renders."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from anticipation.camera import OmniGeometry
from anticipation.errors import ConfigError
from anticipation.world.omnicam import OmniCamera, p2_camera
from anticipation.world.scene import Pose


@pytest.mark.parametrize("make", [OmniCamera, p2_camera])
def test_the_geometry_is_the_rendering_cameras_own(make):
    cam = make()
    geo = OmniGeometry(**{k: v for k, v in cam.params().items() if k in _GEOMETRY_ARGS})
    assert geo.geometry_params() == cam.geometry_params()
    assert geo.robot_center_px == cam.robot_center_px
    assert np.array_equal(geo.visible_mask(), cam.visible_mask())
    pts = np.random.default_rng(0).uniform([-3, -3, 0], [3, 3, 0.3], (200, 3))
    # at the origin pose the robot frame is the world frame
    assert np.allclose(geo.project_robot(pts), cam.project(pts, Pose(0.0, 0.0, 0.0)), atol=1e-9)


_GEOMETRY_ARGS = {
    "image_size",
    "mirror_a_mm",
    "mirror_b_mm",
    "focal_px",
    "height_m",
    "offset_m",
    "max_view_deg",
    "lens_view_deg",
}


@settings(max_examples=50, deadline=None)
@given(theta=st.floats(0.0, np.radians(100.0)))
def test_radius_and_angle_are_inverse(theta):
    geo = OmniGeometry()
    # the inverse goes through arccos, whose error near 0 is about sqrt(2 * 2.2e-16) = 2e-8 rad
    assert geo.theta_of_radius(geo.radius_px(theta)) == pytest.approx(theta, abs=1e-7)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"image_size": 8}, "image_size"),
        ({"focal_px": float("nan")}, "focal_px"),
        ({"offset_m": 5.0}, "offset_m"),
        ({"max_view_deg": 170.0}, "max_view_deg"),
    ],
)
def test_bad_parameters_name_the_field_and_range(kwargs, field):
    with pytest.raises(ConfigError, match=rf"OmniGeometry: parameter '{field}'.*allowed"):
        OmniGeometry(**kwargs)


def test_the_pioneer_camera_keeps_its_viewpoint_over_the_footprint():
    OmniGeometry(offset_m=0.5)  # a geometry alone allows it
    with pytest.raises(ConfigError, match=r"OmniCamera: parameter 'offset_m'.*\[-0.313, 0.313\]"):
        OmniCamera(offset_m=0.5)
