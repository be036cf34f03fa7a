import warnings

import gymnasium as gym
import numpy as np
from gymnasium.utils.env_checker import check_env

import anticipation.envs  # noqa: F401  (registers NaoHead-v0)
from anticipation.world.head import CupMotion, home_cup_position
from anticipation.world.head_env import NaoHeadEnv


def test_check_env_passes():
    env = gym.make("NaoHead-v0", render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    check_env(NaoHeadEnv(max_steps=20), skip_render_check=True)


def _rollout(seed):
    env = NaoHeadEnv(max_steps=15)
    obs, _ = env.reset(seed=seed)
    frames, joints = [obs["image"]], [obs["joints"]]
    for k in range(15):
        obs, r, term, trunc, info = env.step(np.array([0.5 + 0.01 * k, 0.55], np.float32))
        frames.append(obs["image"])
        joints.append(obs["joints"])
    assert trunc and not term
    return np.array(frames), np.array(joints)


def test_same_seed_same_rollout():
    a, ja = _rollout(5)
    b, jb = _rollout(5)
    c, _ = _rollout(6)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(ja, jb)
    assert not np.array_equal(a, c)


def test_observation_holds_only_images_and_joints():
    env = NaoHeadEnv()
    obs, info = env.reset(seed=0, options={"motion": CupMotion.static(home_cup_position())})
    assert set(obs) == {"image", "joints"}
    np.testing.assert_allclose(info["cup_image"], [0.5, 0.5], atol=1e-9)
    # a far command is not reached in one step (limited speed)
    obs, *_ = env.step(np.array([1.0, 0.5662], np.float32))
    assert obs["joints"][0] < 0.55
