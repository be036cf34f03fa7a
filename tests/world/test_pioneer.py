"""PioneerWorld: determinism, camera plumbing, reset, ground-truth pose."""

from __future__ import annotations

import math
import sys
import types

import numpy as np
import pytest

from anticipation.errors import ConfigError, SceneError
from anticipation.world.pioneer import PioneerWorld
from anticipation.world.robot import MoveResult, arc
from anticipation.world.scene import Border, Brick, Pose, Scene


class FakeCamera:
    """A tiny camera: the pose encoded in pixels plus noise from the world's generator."""

    def __init__(self):
        self.calls = 0

    def render(self, scene, pose, rng):
        self.calls += 1
        img = np.zeros((4, 5, 3), dtype=np.uint8)
        img[0, 0] = [
            int(100 + 100 * pose.x) % 256,
            int(100 + 100 * pose.y) % 256,
            len(scene.bricks),
        ]
        img[1:] = rng.integers(0, 256, size=(3, 5, 3), dtype=np.uint8)
        return img


SCENE = Scene("s", Pose(0.0, 0.0, 0.0), (Brick(0.8, 0.0, math.pi / 2),), Border(1.6, 1.1))
COMMANDS = [(60.0, 60.0), (-40.0, 40.0), (20.0, 60.0), (60.0, 60.0), (-60.0, -60.0)] * 3


def rollout(seed):
    world = PioneerWorld(SCENE, camera=FakeCamera(), seed=seed)
    frames = [world.observe()]
    results = []
    for vl, vr in COMMANDS:
        results.append(world.step(vl, vr))
        frames.append(world.observe())
    return results, np.stack(frames), world.pose


def test_same_seed_same_rollout():
    a, fa, pa = rollout(11)
    b, fb, pb = rollout(11)
    assert a == b and pa == pb
    np.testing.assert_array_equal(fa, fb)
    c, fc, pc = rollout(12)
    assert [r.executed for r in c] != [r.executed for r in a]
    assert not np.array_equal(fc, fa)


def test_seed_may_be_a_generator():
    a, fa, _ = rollout(np.random.default_rng(5))
    b, fb, _ = rollout(np.random.default_rng(5))
    assert a == b
    np.testing.assert_array_equal(fa, fb)


def test_step_moves_and_stops_at_contact():
    world = PioneerWorld(SCENE, camera=FakeCamera(), seed=0, speed_noise_mm_s=0.0)
    r = world.step(50.0, 50.0)
    assert isinstance(r, MoveResult) and r.pose == arc(SCENE.robot, 50.0, 50.0, 2.0)
    assert world.pose == r.pose
    for _ in range(10):
        r = world.step(60.0, 60.0)
    assert r.contact and r.contact_with == "bricks[0]"
    assert world.pose.x == pytest.approx(0.8 - 0.0575 - 0.313, abs=1e-5)


def test_reset():
    world = PioneerWorld(SCENE, camera=FakeCamera(), seed=0)
    world.step(60.0, 60.0)
    assert world.reset() == SCENE.robot and world.pose == SCENE.robot
    p = Pose(-0.5, 0.2, 1.0)
    assert world.reset(p) == p and world.pose == p
    with pytest.raises(SceneError, match="PioneerWorld.reset: pose \\(0.8, 0, 0 rad\\) overlaps"):
        world.reset(Pose(0.8, 0.0, 0.0))
    with pytest.raises(SceneError, match="overlaps border"):
        world.reset(Pose(1.5, 0.0, 0.0))


def test_observe_checks_the_camera():
    class Bad:
        def render(self, scene, pose, rng):
            return np.zeros((4, 4), dtype=np.float32)

    world = PioneerWorld(SCENE, camera=Bad(), seed=0)
    with pytest.raises(ConfigError, match="the camera returned float32 \\(4, 4\\)"):
        world.observe()
    with pytest.raises(ConfigError, match="has no render"):
        PioneerWorld(SCENE, camera=object())
    with pytest.raises(ConfigError, match="speed_noise_mm_s = -1.0"):
        PioneerWorld(SCENE, camera=FakeCamera(), speed_noise_mm_s=-1.0)


def test_default_camera_is_omnicam_imported_lazily(monkeypatch):
    fake = types.ModuleType("anticipation.world.omnicam")
    fake.OmniCamera = FakeCamera
    monkeypatch.setitem(sys.modules, "anticipation.world.omnicam", fake)
    world = PioneerWorld(SCENE, seed=0)
    assert isinstance(world.camera, FakeCamera)
    assert world.observe().shape == (4, 5, 3)
