from __future__ import annotations

import importlib.util
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import anticipation.envs  # noqa: F401  (registers the ids)
from anticipation.envs import OmniRobotEnv
from anticipation.errors import ConfigError, SceneError
from anticipation.world.omnicam import OmniCamera
from anticipation.world.robot import PIONEER_LENGTH
from anticipation.world.scene import Brick, Pose, Scene

# check_env's generic RL advice (normalise Box actions to [-1, 1]) does not fit an env whose
# actions are physical wheel speeds in mm/s (the papers' unit); every other warning stays an error.
_NORMALISED = "ignore:.*we recommend using a symmetric and normalized space"


@pytest.mark.filterwarnings(_NORMALISED)
@pytest.mark.parametrize("observation", ["rgb", "retina", "sectors"])
def test_check_env_omnirobot(observation):
    env = gym.make("OmniRobot-v0", observation=observation)
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)


@pytest.mark.filterwarnings(_NORMALISED)
def test_check_env_naohead():
    if importlib.util.find_spec("anticipation.world.head_env") is None:
        pytest.skip("anticipation.world.head_env (P3's NaoHeadEnv) does not exist yet")
    env = gym.make("NaoHead-v0")
    check_env(env.unwrapped, skip_render_check=True)


def test_both_ids_registered():
    assert "OmniRobot-v0" in gym.registry and "NaoHead-v0" in gym.registry
    assert gym.registry["NaoHead-v0"].entry_point == "anticipation.world.head_env:NaoHeadEnv"


def _rollout(seed: int, observation: str = "sectors"):
    env = OmniRobotEnv(observation=observation)
    obs, info = env.reset(seed=seed)
    out = [obs]
    poses = [info["pose"]]
    for a in ([40, 60], [60, 60], [-40, 40], [-20, -20]):
        obs, _, _, _, info = env.step(np.array(a, np.float32))
        out.append(obs)
        poses.append(info["pose"])
    return np.array(out), np.array(poses)


def test_same_seed_same_rollout():
    o1, p1 = _rollout(11)
    o2, p2 = _rollout(11)
    o3, p3 = _rollout(12)
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(p1, p2)
    assert not np.array_equal(p1, p3)  # speed noise differs


def test_forward_moves_the_robot_and_the_sectors():
    o, p = _rollout(0)
    assert p[2, 0] > p[1, 0] + 0.1  # (60, 60) for 2 s: about 12 cm forward
    assert o[2, 0] < o[1, 0]  # the front sector's obstacle came closer


def test_contact_terminates():
    brick = Brick(PIONEER_LENGTH / 2 + 0.05 + 0.0575, 0.0, math.pi / 2)
    env = OmniRobotEnv(Scene("wall", Pose(0, 0, 0), (brick,)), observation="retina")
    env.reset(seed=0)
    _, reward, terminated, truncated, info = env.step(np.array([60.0, 60.0], np.float32))
    assert terminated and not truncated and reward == -1.0
    assert info["contact_with"] == "bricks[0]"
    # stopped at the brick 5 cm ahead (a little earlier when the speed noise turned a corner in)
    assert 0.045 < info["pose"][0] <= 0.05


def test_truncation_and_reset_pose_option():
    env = OmniRobotEnv(observation="sectors", max_episode_steps=2)
    _, info = env.reset(seed=0, options={"pose": (0.1, -0.2, 1.0)})
    np.testing.assert_allclose(info["pose"], [0.1, -0.2, 1.0])
    assert not env.step(np.zeros(2, np.float32))[3]
    assert env.step(np.zeros(2, np.float32))[3]
    with pytest.raises(SceneError, match=r"overlaps bricks\[0\]"):
        env.reset(options={"pose": (0.9, 0.0, 0.0)})  # inside the circle's bricks


def test_bad_options():
    with pytest.raises(ConfigError, match="'observation' = 'depth'; allowed: rgb, retina, sectors"):
        OmniRobotEnv(observation="depth")
    with pytest.raises(ConfigError, match="'max_episode_steps' = 0"):
        OmniRobotEnv(max_episode_steps=0)
    env = OmniRobotEnv()
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(2, np.float32))
    env.reset(seed=0)
    with pytest.raises(ConfigError, match="2 finite wheel speeds"):
        env.step(np.array([np.nan, 0.0]))


def test_render_mode_returns_the_camera_image():
    env = gym.make("OmniRobot-v0", observation="sectors", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (*env.unwrapped.camera.image_size, 3) and frame.dtype == np.uint8
    assert OmniRobotEnv().render() is None


def test_scene_by_shipped_name_and_by_path(tmp_path):
    from anticipation.world.scene import load_shipped, save_scene

    env = OmniRobotEnv("p1-train/train-1")
    assert env.scene == load_shipped("p1-train/train-1")
    path = save_scene(env.scene, tmp_path / "t.yaml")
    assert OmniRobotEnv(path).scene == env.scene
    with pytest.raises(SceneError, match="cannot read the scene file"):
        OmniRobotEnv(str(tmp_path / "missing.yaml"))
    with pytest.raises(ConfigError, match="option 'scene' = 3"):
        OmniRobotEnv(3)


def test_sector_observations_use_p2s_camera_by_default():
    from anticipation.world.omnicam import p2_camera

    assert OmniRobotEnv(observation="sectors").camera.params() == p2_camera().params()
    assert OmniRobotEnv(observation="retina").camera.params() == OmniCamera().params()
