"""Env actions: NaN/Inf refused with a ValueError, finite out-of-range actions clipped (Box rule).

Start positions (``reset(options={"joints": ...})``) are not actions: out-of-range ones are
refused, naming the option, the value and the range (issue 18).

Before issue 20 a NaN action to ``NaoHead-v0`` was accepted and left the joints NaN for the rest
of the episode. Both envs now follow one rule: a finite action outside the action space is
clipped to it, as Gymnasium's continuous-control envs do; a non-finite or misshapen action is
refused with :class:`~anticipation.errors.ConfigError` (a ``ValueError``) and the world is
left as it was.
"""

from __future__ import annotations

import re

import gymnasium as gym
import numpy as np
import pytest

import anticipation.envs  # noqa: F401  (registers the ids)
from anticipation.envs import OmniRobotEnv
from anticipation.errors import ConfigError
from anticipation.world.head import JOINT_HIGH, JOINT_LOW, CupMotion, home_cup_position
from anticipation.world.head_env import NaoHeadEnv

BAD = [
    [np.nan, 0.5],
    [0.5, np.inf],
    [-np.inf, -np.inf],
    [0.5, 0.5, 0.5],
    [0.5],
    "ab",
    None,
    [[0.5], ["x"]],
]


def _head(**kw) -> NaoHeadEnv:
    env = NaoHeadEnv(max_steps=10, **kw)
    env.reset(seed=3, options={"motion": CupMotion.static(home_cup_position())})
    return env


@pytest.mark.parametrize("action", BAD, ids=repr)
def test_head_refuses_non_finite_or_misshapen_actions(action):
    env = _head()
    env.step(np.array([0.6, 0.5], np.float32))
    before = env.world.q.copy()
    with pytest.raises(ConfigError, match="NaoHeadEnv.step: action = .*allowed: 2 finite"):
        env.step(action)
    np.testing.assert_array_equal(env.world.q, before)  # nothing moved, nothing NaN
    obs, *_ = env.step(np.array([0.6, 0.5], np.float32))  # the episode goes on
    assert np.isfinite(obs["joints"]).all()


def test_head_nan_through_gym_make_is_a_value_error():
    env = gym.make("NaoHead-v0", max_steps=5)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="2 finite numbers"):
        env.step(np.array([np.nan, np.nan], np.float32))
    env.close()


def test_head_clips_finite_actions_outside_the_box():
    a, b = _head(), _head()
    for _ in range(3):
        obs_a, *_ = a.step(np.array([7.0, -3.0]))
        obs_b, *_ = b.step(np.array([1.0, 0.0]))
        np.testing.assert_array_equal(obs_a["joints"], obs_b["joints"])
        np.testing.assert_array_equal(obs_a["image"], obs_b["image"])
    assert np.isfinite(obs_a["joints"]).all()


def test_head_refuses_a_non_finite_start_position():
    env = NaoHeadEnv(max_steps=5)
    with pytest.raises(ConfigError, match="reset: option 'joints' = "):
        env.reset(seed=0, options={"joints": [np.nan, 0.5]})


@pytest.mark.parametrize(
    "joints, named",
    [
        ([2.0, 0.5], r"yaw 2 outside"),
        ([0.5, -0.1], r"pitch -0.1 outside"),
        ([2.0, -1.0], r"yaw 2 and pitch -1 outside"),
        ([1.0 + 1e-6, 0.5], r"yaw 1 outside"),  # just above the range: not rounded in
    ],
)
def test_head_refuses_a_start_position_outside_the_joint_range(joints, named):
    # issue 18: refused with a clear error, not clipped as an action is
    env = NaoHeadEnv(max_steps=5)
    with pytest.raises(ConfigError) as err:
        env.reset(seed=0, options={"joints": joints})
    msg = str(err.value)
    assert msg.startswith("NaoHeadEnv.reset: option 'joints' = [")
    assert re.search(named + r" \[0, 1\]", msg), msg
    assert "yaw -119.5° … 119.5°, pitch -38.5° … 29.5°" in msg
    assert "clipped" not in msg


def test_head_start_positions_on_the_range_are_taken_and_a_refused_one_changes_nothing():
    env = NaoHeadEnv(max_steps=5)
    _, info = env.reset(seed=0, options={"joints": [0.0, 1.0]})
    np.testing.assert_allclose(info["joints_rad"], [JOINT_LOW[0], JOINT_HIGH[1]])
    env.step(np.array([0.6, 0.5], np.float32))
    world, q = env.world, env.world.q.copy()
    with pytest.raises(ConfigError, match="outside"):
        env.reset(seed=1, options={"joints": [0.5, 1.5]})
    assert env.world is world
    np.testing.assert_array_equal(env.world.q, q)
    obs, *_ = env.step(np.array([0.6, 0.5], np.float32))  # the episode goes on
    assert np.isfinite(obs["joints"]).all()


def test_head_out_of_range_start_through_gym_make_is_a_value_error():
    env = gym.make("NaoHead-v0")
    with pytest.raises(ValueError, match="option 'joints'.*outside"):
        env.reset(seed=0, options={"joints": [0.5, -3.0]})
    env.close()


@pytest.fixture(scope="module")
def pioneer():
    return OmniRobotEnv(observation="sectors", max_episode_steps=50)


@pytest.mark.parametrize("action", BAD, ids=repr)
def test_pioneer_refuses_non_finite_or_misshapen_actions(pioneer, action):
    _, info = pioneer.reset(seed=0)
    with pytest.raises(ConfigError, match="OmniRobotEnv.step: action .*2 finite wheel speeds"):
        pioneer.step(action)
    assert pioneer._world.pose == pioneer.scene.robot  # not moved


def test_pioneer_clips_finite_actions_outside_the_box(pioneer):
    pioneer.reset(seed=4)
    _, _, _, _, clipped = pioneer.step(np.array([1e6, -1e6]))
    pioneer.reset(seed=4)
    _, _, _, _, bound = pioneer.step(np.array([60.0, -60.0]))
    np.testing.assert_array_equal(clipped["pose"], bound["pose"])
    np.testing.assert_array_equal(clipped["executed"], bound["executed"])


def test_pioneer_refuses_a_non_finite_start_pose(pioneer):
    for pose in ([np.nan, 0.0, 0.0], [0.0, 0.0, np.inf], [0.0, 0.0], "xyz"):
        with pytest.raises(ConfigError, match="option 'pose' = .*3 finite numbers"):
            pioneer.reset(seed=0, options={"pose": pose})
