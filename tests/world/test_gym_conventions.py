"""The envs follow Gymnasium's conventions (issue 18, "Gymnasium").

``max_episode_steps`` lives in the registration and ``TimeLimit`` enforces it (before,
``gym.make("OmniRobot-v0", max_episode_steps=150)`` still ended at 100 steps, NaoHead at 300);
both envs can be made by the ``"module:id"`` form of the module that defines them; OmniRobot's
``normalised_actions`` gives the ``[-1, 1]`` box stock RL libraries explore.

Rendering is replaced by a constant image where only the episode length is tested (the camera
costs ~35 ms a step; the step logic is what matters here).
"""

from __future__ import annotations

import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import anticipation.envs  # noqa: F401  (registers the ids)
from anticipation import envs as envs_module
from anticipation.envs import OmniRobotEnv
from anticipation.errors import ConfigError
from anticipation.world import head_env as head_module
from anticipation.world.head import HeadWorld
from anticipation.world.omnicam import OmniCamera


@pytest.fixture
def no_rendering(monkeypatch):
    monkeypatch.setattr(OmniRobotEnv, "_observe", lambda self: np.zeros((10,), np.float32))
    monkeypatch.setattr(HeadWorld, "observe", lambda self: np.zeros((120, 160, 3), np.uint8))


def _episode_length(env: gym.Env, action: np.ndarray, limit: int = 1000) -> int:
    env.reset(seed=0)
    for n in range(1, limit + 1):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            assert truncated and not terminated
            return n
    raise AssertionError(f"no episode end within {limit} steps")


def test_the_registrations_carry_max_episode_steps():
    assert gym.spec("OmniRobot-v0").max_episode_steps == envs_module.MAX_EPISODE_STEPS == 100
    assert gym.spec("NaoHead-v0").max_episode_steps == head_module.MAX_EPISODE_STEPS == 300


@pytest.mark.parametrize(("steps", "expected"), [(None, 100), (150, 150), (7, 7)])
def test_omnirobot_episodes_end_at_the_time_limit(no_rendering, steps, expected):
    kw = {} if steps is None else {"max_episode_steps": steps}
    env = gym.make("OmniRobot-v0", observation="sectors", **kw)
    assert _episode_length(env, np.zeros(2, np.float32)) == expected
    env.close()


@pytest.mark.parametrize(("steps", "expected"), [(None, 300), (350, 350)])
def test_nao_head_episodes_end_at_the_time_limit(no_rendering, steps, expected):
    kw = {} if steps is None else {"max_episode_steps": steps}
    env = gym.make("NaoHead-v0", **kw)
    assert _episode_length(env, np.full(2, 0.5, np.float32)) == expected
    world = env.unwrapped.world
    # the cup's random trajectory covers the whole episode, however long
    assert world.motion.duration >= world.t
    env.close()


def test_a_directly_built_env_truncates_only_with_its_own_limit(no_rendering):
    assert (
        _episode_length(OmniRobotEnv(observation="sectors", max_episode_steps=3), np.zeros(2)) == 3
    )
    env = OmniRobotEnv(observation="sectors")
    env.reset(seed=0)
    for _ in range(101):
        assert not env.step(np.zeros(2))[3]
    with pytest.raises(ConfigError, match=r"'max_steps' = 0; allowed: an int >= 1 or None"):
        head_module.NaoHeadEnv(max_steps=0)


@pytest.mark.parametrize(
    ("module", "env_id"),
    [
        ("anticipation.envs", "OmniRobot-v0"),
        ("anticipation.world.head_env", "NaoHead-v0"),
        ("anticipation.envs", "NaoHead-v0"),
    ],
)
def test_each_env_is_made_from_the_module_that_defines_it(monkeypatch, module, env_id):
    # as in a fresh interpreter: the id not yet registered, the module not yet imported
    monkeypatch.delitem(gym.registry, env_id)
    monkeypatch.delitem(sys.modules, module)
    kwargs = {"observation": "sectors"} if env_id == "OmniRobot-v0" else {}
    env = gym.make(f"{module}:{env_id}", **kwargs)
    assert env.spec.max_episode_steps == (100 if env_id == "OmniRobot-v0" else 300)
    env.close()


def _speed_env(**kw) -> OmniRobotEnv:
    camera = OmniCamera(image_size=16, focal_px=10.0, noise_std=0.0)
    return OmniRobotEnv(observation="rgb", camera=camera, speed_noise_mm_s=0.0, **kw)


def test_normalised_actions_map_the_unit_box_to_the_wheel_speeds():
    env = _speed_env(normalised_actions=True)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    ref = _speed_env()
    env.reset(seed=0)
    ref.reset(seed=0)
    for unit, mm_s in (([0.5, -0.25], [30.0, -15.0]), ([3.0, -1.0], [60.0, -60.0])):
        *_, info = env.step(np.array(unit, np.float32))
        *_, ref_info = ref.step(np.array(mm_s, np.float32))
        np.testing.assert_allclose(info["executed"], mm_s)  # finite values outside clipped
        np.testing.assert_allclose(info["pose"], ref_info["pose"])
    with pytest.raises(ConfigError, match=r"2 finite normalised wheel speeds in \[-1, 1\]"):
        env.step(np.array([np.nan, 0.0]))


def test_normalised_actions_pass_gymnasiums_checker():
    check_env(_speed_env(normalised_actions=True), skip_render_check=True)
    env = gym.make("OmniRobot-v0", observation="sectors", normalised_actions=True)
    assert env.action_space.low.tolist() == [-1.0, -1.0]
    env.close()
    with pytest.raises(ConfigError, match="'normalised_actions' = 'yes'; allowed: True or False"):
        OmniRobotEnv(normalised_actions="yes")
