"""Scene files: validation messages, YAML round trip, atomic save, shipped-scene lookup."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from anticipation.errors import SceneError
from anticipation.world.scene import (
    NF_BRICK,
    NF_ORIENTATIONS,
    Border,
    Brick,
    Pose,
    Scene,
    brick_polygons,
    load_scene,
    load_shipped,
    penetration_depth,
    polygon_distance,
    save_scene,
    scene_from_dict,
    scene_to_dict,
    shipped_scene_paths,
)


def base() -> dict:
    return {
        "name": "s",
        "robot": {"x": 0.0, "y": 0.0, "heading_deg": 0.0},
        "bricks": [{"x": 1.0, "y": 0.0, "yaw_deg": 0.0}],
        "border": {"shape": "oval", "a": 1.6, "b": 1.1},
    }


def _set(path, value):
    def apply(d):
        *head, last = path
        for key in head:
            d = d[key]
        d[last] = value

    return apply


def _pop(path):
    def apply(d):
        *head, last = path
        for key in head:
            d = d[key]
        del d[last]

    return apply


def _append(brick):
    return lambda d: d["bricks"].append(brick)


ERRORS = [
    (
        _set(["colour"], "red"),
        "a.yaml: field 'colour' is an unknown key; allowed: keys name, robot, bricks "
        "(optional: description, label, distance_m, border)",
    ),
    (
        _pop(["robot"]),
        "a.yaml: field 'robot' is missing; allowed: keys name, robot, bricks "
        "(optional: description, label, distance_m, border)",
    ),
    (
        _pop(["robot", "heading_deg"]),
        "a.yaml: field 'robot.heading_deg' is missing; allowed: keys x, y, heading_deg",
    ),
    (
        _set(["bricks", 0, "z"], 1),
        "a.yaml: field 'bricks[0].z' is an unknown key; allowed: keys x, y, yaw_deg "
        "(optional: size)",
    ),
    (
        _set(["bricks", 0, "x"], float("nan")),
        "a.yaml: field 'bricks[0].x' = nan is not finite; allowed: a finite number (m)",
    ),
    (
        _set(["bricks", 0, "yaw_deg"], float("inf")),
        "a.yaml: field 'bricks[0].yaw_deg' = inf is not finite; allowed: a finite number (deg)",
    ),
    (
        _set(["robot", "x"], "abc"),
        "a.yaml: field 'robot.x' = 'abc' is not a number; allowed: a finite number (m)",
    ),
    (
        _set(["robot", "x"], True),
        "a.yaml: field 'robot.x' = True is not a number; allowed: a finite number (m)",
    ),
    (
        _set(["bricks", 0, "size"], [0.24, 0.1]),
        "a.yaml: field 'bricks[0].size' = [0.24, 0.1] is not a list of 3; allowed: three "
        "finite numbers > 0 [length, width, height] (m)",
    ),
    (
        _set(["bricks", 0, "size"], [0.24, 0.0, 0.07]),
        "a.yaml: field 'bricks[0].size' = [0.24, 0.0, 0.07] has a size <= 0; allowed: three "
        "finite numbers > 0 [length, width, height] (m)",
    ),
    (
        _set(["label"], "maybe"),
        "a.yaml: field 'label' = 'maybe' is not a known label; allowed: dead_end, passage, "
        "center, not_center, none",
    ),
    (
        _set(["distance_m"], -0.1),
        "a.yaml: field 'distance_m' = -0.1 is negative; allowed: a number >= 0 (m)",
    ),
    (
        _set(["border", "shape"], "circle"),
        "a.yaml: field 'border.shape' = 'circle' is unknown; allowed: oval",
    ),
    (
        _set(["border", "b"], 0),
        "a.yaml: field 'border.b' = 0.0 is not > 0; allowed: a number > 0 (m)",
    ),
    (
        _append({"x": 1.1, "y": 0.05, "yaw_deg": 30.0}),
        "a.yaml: field 'bricks[1]' overlaps bricks[0] by 0.115 m; allowed: bricks that touch "
        "at most (move one of them apart)",
    ),
    (
        _append({"x": 0.3, "y": 0.0, "yaw_deg": 0.0}),
        "a.yaml: field 'robot' footprint overlaps bricks[1] by 0.115 m; allowed: a pose whose "
        "0.626 x 0.505 m footprint is clear of every brick",
    ),
    (
        _set(["robot", "x"], -1.4),
        "a.yaml: field 'robot' footprint at (-1.4, 0) leaves the border; allowed: a pose whose "
        "footprint lies inside the ellipse (x/1.6)^2 + (y/1.1)^2 <= 1",
    ),
    (
        _set(["bricks"], {"x": 1}),
        "a.yaml: field 'bricks' = {'x': 1} is not a list; allowed: a list of bricks",
    ),
    (_set(["name"], 3), "a.yaml: field 'name' = 3 is not a string; allowed: free text"),
    (
        _set(["robot"], [1, 2]),
        "a.yaml: field 'robot' = [1, 2] is not a mapping; allowed: a mapping of keys x, y, "
        "heading_deg",
    ),
]


@pytest.mark.parametrize(("change", "message"), ERRORS)
def test_validation_messages(change, message):
    d = base()
    change(d)
    with pytest.raises(SceneError) as info:
        scene_from_dict(d, "a.yaml")
    assert str(info.value) == message


def test_base_is_valid_and_defaults():
    scene = scene_from_dict(base(), "a.yaml")
    assert scene.bricks[0].size == NF_BRICK
    assert scene.border == Border(1.6, 1.1)
    assert scene.label is None and scene.distance_m is None and scene.description == ""


def test_touching_bricks_are_allowed():
    d = base()
    d["bricks"].append({"x": 1.24, "y": 0.0, "yaw_deg": 0.0})  # end to end, touching
    d["bricks"].append({"x": 1.0, "y": 0.115, "yaw_deg": 0.0})  # side by side
    scene = scene_from_dict(d, "a.yaml")
    polys = brick_polygons(scene.bricks)
    assert penetration_depth(polys[0], polys[1]) == pytest.approx(0.0, abs=1e-12)


def test_robot_overlap_is_exact_not_by_bounding_discs():
    # A brick rotated 45 deg just beyond the robot's front-left corner: the bounding discs
    # overlap, the polygons do not.
    corner = np.array([0.313, 0.2525])
    d = base()
    half_diag = math.hypot(0.12, 0.0575)
    centre = corner + (half_diag + 1e-3) * np.array([1.0, 1.0]) / math.sqrt(2)
    ang = math.degrees(math.atan2(0.0575, 0.12)) + 45.0  # a corner pointing at the robot
    d["bricks"] = [{"x": float(centre[0]), "y": float(centre[1]), "yaw_deg": ang}]
    scene_from_dict(d, "a.yaml")  # no error
    d["bricks"][0]["x"] -= 2e-3
    d["bricks"][0]["y"] -= 2e-3
    with pytest.raises(SceneError, match="footprint overlaps bricks"):
        scene_from_dict(d, "a.yaml")


def test_polygon_distance_reference():
    a = Brick(0.0, 0.0, 0.0)
    b = Brick(1.0, 0.0, 0.0)
    c = Brick(1.0, 1.0, 0.0)
    pa, pb, pc = brick_polygons([a, b, c])
    assert float(polygon_distance(pa, pb)) == pytest.approx(1.0 - 0.24)
    assert float(polygon_distance(pa, pc)) == pytest.approx(math.hypot(0.76, 1 - 0.115))
    assert float(polygon_distance(pa, pa)) == 0.0


def test_brick_corners_match_polygons():
    b = Brick(0.3, -0.2, 0.7, NF_ORIENTATIONS["on_end"])
    np.testing.assert_allclose(brick_polygons([b])[0], np.array(b.corners()), atol=1e-15)


# ---- round trip ---------------------------------------------------------------------------

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
degrees = st.floats(-720, 720, allow_nan=False, allow_infinity=False)
decimal_degrees = st.integers(-7_200_000, 7_200_000).map(lambda i: i / 10_000)
sizes = st.one_of(
    st.sampled_from([list(s) for s in NF_ORIENTATIONS.values()]),
    st.lists(st.floats(0.01, 0.2), min_size=3, max_size=3),
)


@st.composite
def scene_dicts(draw, angles=decimal_degrees):
    n = draw(st.integers(0, 5))
    bricks = []
    for i in range(n):  # one brick per 0.5 m cell: no overlaps
        bricks.append(
            {
                "x": 1.0 + 0.5 * i + draw(st.floats(-0.05, 0.05)),
                "y": draw(st.floats(-0.05, 0.05)),
                "yaw_deg": draw(angles),
                "size": draw(sizes),
            }
        )
    d = {"name": draw(st.text(max_size=20))}
    if draw(st.booleans()):
        d["description"] = draw(st.text(min_size=1, max_size=200))
    if draw(st.booleans()):
        d["label"] = draw(st.sampled_from(["dead_end", "passage", "center", "none"]))
    if draw(st.booleans()):
        d["distance_m"] = draw(st.floats(0, 10))
    d["robot"] = {
        "x": draw(st.floats(-0.1, 0.1)),
        "y": draw(st.floats(-0.1, 0.1)),
        "heading_deg": draw(angles),
    }
    d["bricks"] = bricks
    if draw(st.booleans()):
        d["border"] = {"shape": "oval", "a": 10.0 + draw(st.floats(0, 5)), "b": 8.0}
    return d


@settings(max_examples=60, deadline=None)
@given(scene_dicts())
def test_dict_and_file_round_trip(tmp_path_factory, d):
    scene = scene_from_dict(d, "<test>")
    assert scene_to_dict(scene) == d
    path = tmp_path_factory.mktemp("rt") / "s.yaml"
    save_scene(scene, path)
    assert load_scene(path) == scene
    text = path.read_text(encoding="utf-8")
    save_scene(load_scene(path), path)
    assert path.read_text(encoding="utf-8") == text


@settings(max_examples=40, deadline=None)
@given(scene_dicts(angles=degrees))
def test_any_degrees_give_a_canonical_dict(d):
    # Several float degree values can map to one angle in radians: the dict written back is
    # the canonical (shortest) one, and it describes exactly the same scene.
    scene = scene_from_dict(d, "<test>")
    canonical = scene_to_dict(scene)
    assert scene_from_dict(canonical, "<test>") == scene
    assert scene_to_dict(scene_from_dict(canonical, "<test>")) == canonical


@settings(max_examples=60, deadline=None)
@given(degrees, finite)
def test_angles_round_trip_exactly(deg, x):
    scene = Scene("a", Pose(x, 0.0, math.radians(deg)), (Brick(x + 5.0, 0.0, math.radians(deg)),))
    again = scene_from_dict(yaml.safe_load(yaml.safe_dump(scene_to_dict(scene))), "<t>")
    assert again == scene


@settings(max_examples=60, deadline=None)
@given(st.floats(-7, 7, allow_nan=False))
def test_arbitrary_radians_round_trip_within_one_ulp(rad):
    scene = Scene("a", Pose(0.0, 0.0, rad))
    again = scene_from_dict(scene_to_dict(scene), "<t>")
    assert abs(again.robot.heading - rad) <= math.ulp(rad) + 1e-300


def test_save_is_atomic_and_refuses_invalid(tmp_path):
    path = tmp_path / "s.yaml"
    good = scene_from_dict(base(), "x")
    save_scene(good, path)
    before = path.read_text()
    bad = Scene("bad", Pose(1.0, 0.0, 0.0), good.bricks, good.border)  # robot inside a brick
    with pytest.raises(SceneError, match=str(path)):
        save_scene(bad, path)
    assert path.read_text() == before
    assert os.listdir(tmp_path) == ["s.yaml"]  # no temporary left behind


def test_saved_file_is_readable_yaml(tmp_path):
    path = save_scene(scene_from_dict(base(), "x"), tmp_path / "s.yaml")
    text = path.read_text()
    assert "  - {x: 1.0, y: 0.0, yaw_deg: 0.0, size: [0.24, 0.115, 0.071]}" in text
    assert "robot: {x: 0.0, y: 0.0, heading_deg: 0.0}" in text


def test_load_errors(tmp_path):
    with pytest.raises(SceneError, match="cannot read the scene file"):
        load_scene(tmp_path / "missing.yaml")
    p = tmp_path / "broken.yaml"
    p.write_text("name: [unclosed\n")
    with pytest.raises(SceneError, match="broken.yaml: not valid YAML"):
        load_scene(p)
    p.write_text("- 1\n- 2\n")
    with pytest.raises(SceneError, match="'<document>' = \\[1, 2\\] is not a mapping"):
        load_scene(p)


# ---- shipped scenes lookup -----------------------------------------------------------------


def test_shipped_groups_and_lookup():
    counts = {g: len(shipped_scene_paths(g)) for g in ("p1-train", "p1-deadend", "p2-circle")}
    assert counts == {"p1-train": 4, "p1-deadend": 16, "p2-circle": 1}
    dist = [p.stem for p in shipped_scene_paths("p1-distance")]
    assert sum(s.startswith("setup1-") for s in dist) == 14
    assert sum(s.startswith("setup2-") for s in dist) == 13
    assert len(shipped_scene_paths()) == 4 + 27 + 16 + 1
    assert load_shipped("p2-circle/circle") == load_shipped("circle.yaml")
    assert load_shipped("setup2-22_5cm").distance_m == pytest.approx(0.225)
    with pytest.raises(SceneError, match="'nope' is not a shipped scene; allowed: p1-deadend/01-u"):
        load_shipped("nope")
    with pytest.raises(SceneError, match="unknown group 'p9'; allowed: p1-train, p1-distance"):
        shipped_scene_paths("p9")
