"""P2's validation goal sets: circles of P2 Fig. 1's kind with other layouts, and goal seeds."""

import math

import numpy as np
import pytest

from anticipation.world.scene import load_scene, shipped_scene_paths, validate_scene
from anticipation.world.validation import (
    P2_BRICKS,
    P2_INNER_RADIUS_M,
    P2_MAX_GAP_DEG,
    P2_START_OFFSET_M,
    validation_circles,
    validation_goal_seeds,
)


def _shipped_circle():
    return load_scene(shipped_scene_paths("p2-circle")[0])


def test_validation_circles_are_seeded_and_nest():
    a, b = validation_circles(seed=11, n=3), validation_circles(seed=11, n=3)
    assert a == b
    assert validation_circles(seed=12, n=3) != a
    assert validation_circles(seed=11, n=5)[:3] == a
    assert validation_goal_seeds(seed=11, n=5)[:3] == validation_goal_seeds(seed=11, n=3)
    assert validation_goal_seeds(seed=11) != validation_goal_seeds(seed=12)


def test_validation_circles_are_valid_circles_of_p2s_kind():
    on_end = (0.115, 0.071, 0.24)
    for s in validation_circles(n=6):
        validate_scene(s)
        assert P2_BRICKS[0] <= len(s.bricks) <= P2_BRICKS[1]
        assert all(b.size == on_end for b in s.bricks)
        xy = np.array([(b.x, b.y) for b in s.bricks])
        r = np.hypot(xy[:, 0], xy[:, 1]) - on_end[1] / 2
        assert P2_INNER_RADIUS_M[0] - 0.021 <= r.min() and r.max() <= P2_INNER_RADIUS_M[1] + 0.021
        t = np.sort(np.degrees(np.arctan2(xy[:, 1], xy[:, 0])) % 360.0)
        assert np.diff(t, append=t[0] + 360.0).max() <= P2_MAX_GAP_DEG
        assert math.hypot(s.robot.x, s.robot.y) <= P2_START_OFFSET_M + 1e-9


def test_validation_circles_differ_from_the_shipped_one_and_span_the_radii():
    shipped = _shipped_circle()
    scenes = validation_circles(n=3)
    assert all(s.bricks != shipped.bricks for s in scenes)
    assert all(s.robot != shipped.robot for s in scenes)
    radii = [float(s.description.split("inner radius ")[1].split(" m")[0]) for s in scenes]
    lo, hi = P2_INNER_RADIUS_M
    third = (hi - lo) / 3
    assert sorted(int((r - lo) // third) for r in radii) == [0, 1, 2]


def test_validation_goal_seeds_are_not_the_test_runs_seeds():
    from anticipation.experiments._keys import derive_seed

    seeds = validation_goal_seeds(n=8)
    assert len(set(seeds)) == 8 and all(2**40 <= s < 2**62 for s in seeds)
    test_seeds = {s for s in range(10)} | {
        derive_seed(s, "p2.table1", "comparison", r) for s in range(10) for r in range(1, 9)
    }
    assert not test_seeds & set(seeds)


@pytest.mark.parametrize("k", range(3))
def test_p2s_sectors_see_the_circle_from_the_start_as_in_the_shipped_one(k):
    # what P2's sector sensor reads at the start lies inside what it reads in P2's circle
    # (where the model learned): every sector sees a brick, and the values stay around the
    # circle's 55-66 px and P2 §3.2's goals (50-65 px)
    from anticipation.sensing.sectors import SectorSensor
    from anticipation.world.omnicam import p2_camera
    from anticipation.world.pioneer import PioneerWorld

    scene = validation_circles(n=3)[k]
    world = PioneerWorld(scene, camera=p2_camera(), seed=k)
    sensor = SectorSensor(world.camera)
    blind = np.asarray(sensor.process(np.zeros((*sensor.image_size, 3), dtype=np.uint8)))
    v = np.asarray(sensor.process(world.observe()), dtype=np.float64)
    assert not np.any(np.abs(v - blind) < 1e-3)
    assert 48.0 <= v.min() and v.max() <= 72.0, v
