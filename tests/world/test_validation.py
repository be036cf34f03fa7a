import numpy as np

from anticipation.world.scene import validate_scene
from anticipation.world.scenes._generate import avoidance_verdict
from anticipation.world.validation import (
    DEADEND_KINDS,
    validation_arenas,
    validation_deadends,
    validation_distances,
)


def test_validation_deadends_are_labelled_by_the_true_geometry():
    scenes = validation_deadends()
    assert len(scenes) == 2 * len(DEADEND_KINDS)
    assert sorted({s.label for s in scenes}) == ["dead_end", "passage"]
    for s in scenes:
        validate_scene(s)
        verdict, _, contact = avoidance_verdict(s)
        assert verdict == s.label and not contact, s.name


def test_validation_scenes_are_deterministic_and_differ_from_the_test_setups():
    from anticipation.world.scene import load_scene, shipped_scene_paths

    a, b = validation_deadends(seed=3), validation_deadends(seed=3)
    assert a == b
    assert validation_deadends(seed=4) != a
    shipped = {tuple(load_scene(p).bricks) for p in shipped_scene_paths("p1-deadend")}
    assert not shipped & {tuple(s.bricks) for s in validation_deadends()}


def test_validation_distances_put_the_obstacle_at_the_stated_distance():
    from anticipation.world.robot import PIONEER_LENGTH, sector_distances

    scenes = validation_distances()
    d = np.array([s.distance_m for s in scenes])
    np.testing.assert_allclose(d, np.arange(0.20, 0.851, 0.05), atol=1e-9)
    for s in scenes:
        validate_scene(s)
        front = sector_distances(s, s.robot)[1] - PIONEER_LENGTH / 2
        assert abs(front - s.distance_m) < 0.03, (s.name, front)


def test_validation_arenas_are_valid_and_seeded():
    arenas = validation_arenas(n=2)
    assert len(arenas) == 2 and all(8 <= len(s.bricks) <= 12 for s in arenas)
    assert validation_arenas(n=2) == arenas
