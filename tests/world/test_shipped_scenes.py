"""The shipped scenes: they load, and their geometry is what the papers and files claim."""

from __future__ import annotations

import math

import numpy as np
import pytest

from anticipation.world.robot import (
    PIONEER_LENGTH,
    PIONEER_WIDTH,
    border_inside,
    brick_clearance,
    distance_to_front_obstacle,
    move,
    overlap,
    sector_distances,
)
from anticipation.world.scene import (
    NF_ORIENTATIONS,
    Pose,
    brick_polygons,
    dump_scene,
    inside_ellipse,
    load_scene,
    polygon_distance,
    shipped_scene_paths,
)
from anticipation.world.scenes import _generate

ALL = shipped_scene_paths()


@pytest.mark.parametrize("path", ALL, ids=[f"{p.parent.name}/{p.stem}" for p in ALL])
def test_every_shipped_scene_loads_and_is_nf(path):
    scene = load_scene(path)
    assert "Fig." in scene.description
    nf = {tuple(s) for s in NF_ORIENTATIONS.values()}
    assert all(b.size in nf for b in scene.bricks)
    assert overlap(scene, scene.robot) is None


def test_files_are_what_the_generator_writes():
    generated = {
        f"{group}/{_generate.file_stem(s)}": dump_scene(s)
        for group, scenes in _generate.all_scenes().items()
        for s in scenes
    }
    shipped = {f"{p.parent.name}/{p.stem}": p.read_text(encoding="utf-8") for p in ALL}
    assert shipped == generated


def test_distance_setups():
    scenes = [load_scene(p) for p in shipped_scene_paths("p1-distance")]
    got = {}
    for s in scenes:
        setup = s.name.split("-")[2]
        d = distance_to_front_obstacle(s, s.robot)
        assert d == pytest.approx(s.distance_m, abs=1e-9)
        front = s.bricks[0]
        assert front.size == NF_ORIENTATIONS["on_end" if setup == "setup1" else "lying"]
        assert len(s.bricks) == 3  # the obstacle ahead and two distractors
        got.setdefault(setup, []).append(round(s.distance_m * 1000))
    assert sorted(got["setup1"]) == list(range(200, 851, 50))
    assert sorted(got["setup2"]) == list(range(225, 826, 50))


def _gaps(scene):
    polys = brick_polygons(scene.bricks)
    return np.array(
        [float(polygon_distance(polys[i], polys[i + 1])) for i in range(len(polys) - 1)]
    )


def test_deadend_gaps_and_labels():
    scenes = [load_scene(p) for p in shipped_scene_paths("p1-deadend")]
    labels = [s.label for s in scenes]
    assert labels.count("dead_end") == 8 and labels.count("passage") == 8
    arrangements = {tuple(s.bricks) for s in scenes}
    assert len(arrangements) == 8  # 8 arrangements, each at two headings
    for s in scenes:
        gaps = _gaps(s)
        if s.label == "dead_end":
            assert gaps.max() < PIONEER_WIDTH, s.name
        else:
            assert (gaps > PIONEER_WIDTH).sum() == 1, s.name
            assert np.sort(gaps)[-2] < PIONEER_WIDTH
        # the robot stands at the entrance, the arrangement ahead of it
        assert all(b.x > 0.3 for b in s.bricks)
    # Setup 16 is a passage (P1 Figs. 12 and 17 move through it).
    assert scenes[15].name.startswith("p1-deadend-16") and scenes[15].label == "passage"


@pytest.mark.parametrize("path", shipped_scene_paths("p1-deadend"), ids=lambda p: p.stem)
def test_avoidance_rules_cannot_escape_a_dead_end(path):
    """P1 §4.2's rules on the true geometry: dead ends end as 'dead end' (the robot cannot
    turn round and leave by the entrance), passages as 'passage' -- with and without noise."""
    scene = load_scene(path)
    verdict, poses, contact = _generate.avoidance_verdict(scene)
    assert verdict == scene.label and not contact
    for seed in range(3):
        rng = np.random.default_rng(seed)
        verdict, poses, _ = _generate.avoidance_verdict(scene, rng=rng, noise_mm_s=6.0)
        assert verdict == scene.label
        assert max(abs(math.remainder(p.heading, 2 * math.pi)) for p in poses) < math.radians(90)
        if scene.label == "passage":
            _drive_on_through_the_gap(scene, poses[-1], rng)


def _drive_on_through_the_gap(scene, pose, rng, max_steps=10):
    """Keep applying the rules after the 'passage' verdict: the robot passes the exit gap
    (its rear bumper beyond the two bricks bounding the widest gap) without touching a brick
    and without a dead-end stop on the way."""
    polys = brick_polygons(scene.bricks)
    k = int(np.argmax(_gaps(scene)))
    far = max(polys[k][:, 0].max(), polys[k + 1][:, 0].max())
    for _ in range(max_steps):
        if pose.x - PIONEER_LENGTH / 2 > far:
            return
        left, front, right = sector_distances(scene, pose) - _generate.FRONT
        assert front > _generate.STOP_FRONT, scene.name
        cmd = _generate.avoidance_command(left, front, right)
        res = move(scene, pose, *cmd, rng=rng, noise_mm_s=6.0)
        assert not res.contact, scene.name
        pose = res.pose
    raise AssertionError(f"{scene.name}: still short of the exit gap at x = {far:.3f} m")


def test_deadend_difference_lies_within_the_retina_range():
    """Every brick -- hence every closing wall and every exit gap -- begins at most 0.85 m
    ahead of the front bumper at the start pose, inside the retina's range (about 0.95 m)."""
    for path in shipped_scene_paths("p1-deadend"):
        s = load_scene(path)
        for poly in brick_polygons(s.bricks):
            ahead = (poly - [s.robot.x, s.robot.y]) @ [
                math.cos(s.robot.heading),
                math.sin(s.robot.heading),
            ]
            assert ahead.min() - PIONEER_LENGTH / 2 <= 0.85, s.name


def test_deadend_start_images_tell_dead_ends_from_passages():
    """P1 Fig. 13 judges from the start image alone, so every dead end's start retina must
    differ from every passage's by clearly more than the camera noise (> 0.3 in some pixel;
    another noise seed changes a retina pixel by at most about 0.05).
    """
    from anticipation.sensing.retina import Retina
    from anticipation.world.pioneer import PioneerWorld

    scenes = [load_scene(p) for p in shipped_scene_paths("p1-deadend")]
    images, retina = [], None
    for k, s in enumerate(scenes):
        world = PioneerWorld(s, seed=k)
        if retina is None:
            retina = Retina(world.camera) if hasattr(world, "camera") else Retina()
        images.append(retina.process(world.observe()))
    dead = [im for im, s in zip(images, scenes, strict=True) if s.label == "dead_end"]
    open_ = [im for im, s in zip(images, scenes, strict=True) if s.label == "passage"]
    diffs = np.array([[np.abs(a - b).max() for b in open_] for a in dead])
    assert diffs.shape == (8, 8)
    assert diffs.min() > 0.3
    # the same arrangement rendered with another noise seed stays the same image
    again = retina.process(PioneerWorld(scenes[0], seed=99).observe())
    assert np.abs(again - images[0]).max() < 0.1


def _point_polygon_distance(x, poly):
    a, b = poly, np.roll(poly, -1, axis=0)
    t = np.clip(((x - a) * (b - a)).sum(-1) / ((b - a) ** 2).sum(-1), 0, 1)
    return float(np.linalg.norm(a + t[:, None] * (b - a) - x, axis=-1).min())


def test_circle():
    (path,) = shipped_scene_paths("p2-circle")
    s = load_scene(path)
    assert len(s.bricks) == 15 and s.label == "center"
    polys = brick_polygons(s.bricks)
    # inner diameter 1.80 m: the nearest point of every brick is 0.90 m from the centre
    nearest = [_point_polygon_distance(np.zeros(2), p) for p in polys]
    np.testing.assert_allclose(nearest, 0.90, atol=1e-4)
    # the centre, seen from there, is equally far in every direction (a full ring)
    ring = sector_distances(s, Pose(0.0, 0.0, 0.0), tuple(range(0, 360, 36)), 36.0)
    assert np.all(ring < 0.95)


def test_training_arenas_give_room_and_encounters():
    scenes = [load_scene(p) for p in shipped_scene_paths("p1-train")]
    assert len({s.bricks for s in scenes}) == 4
    rng = np.random.default_rng(0)
    box = rng.uniform([-1.2, -0.8, -math.pi], [1.2, 0.8, math.pi], size=(400, 3))
    empty = sum(border_inside(scenes[0], Pose(*p)) for p in box)
    for s in scenes:
        assert (s.border.a, s.border.b) == (1.6, 1.1)
        for poly in brick_polygons(s.bricks):
            assert inside_ellipse(poly, s.border.a, s.border.b).all()
        assert len(s.bricks) >= 8
        free, near, mid, bearings = 0, 0, 0, set()
        for p in box:
            pose = Pose(*p)
            if overlap(s, pose) is not None:
                continue
            free += 1
            clearance = brick_clearance(s, pose)
            mid += 0.17 <= clearance < 0.6
            if clearance < 0.17:
                near += 1
                sectors = sector_distances(s, pose, tuple(range(0, 360, 36)), 36.0)
                bearings.add(int(np.argmin(sectors)))
        assert free > 0.3 * empty, s.name  # room to move about: > 30 % of the empty arena's
        assert near > 0.3 * free, s.name  # close encounters (< 17 cm) are common
        assert mid > 0.15 * free, s.name  # ... and so are poses with bricks 17-60 cm away
        assert len(bearings) >= 8, s.name  # ... from (almost) every side of the robot
