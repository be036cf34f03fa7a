"""Gymnasium environments of the project's worlds.

Importing this module registers ``OmniRobot-v0`` (:class:`OmniRobotEnv`, the Pioneer with its
omnidirectional camera, P1 and P2) and ``NaoHead-v0`` (``anticipation.world.head_env:
NaoHeadEnv``, the NAO head of P3)::

    import gymnasium as gym
    import anticipation.world.envs  # noqa: F401  (registers the ids)

    env = gym.make("OmniRobot-v0", observation="sectors")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(np.array([50.0, 50.0], np.float32))
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from anticipation.errors import ConfigError, SceneError
from anticipation.world.omnicam import OmniCamera
from anticipation.world.pioneer import PioneerWorld
from anticipation.world.robot import INTERVAL_S
from anticipation.world.scene import Pose, Scene, load_scene, load_shipped

__all__ = ["OmniRobotEnv", "p2_circle_scene", "OBSERVATIONS"]

OBSERVATIONS = ("rgb", "retina", "sectors")
"""Allowed values of :class:`OmniRobotEnv`'s ``observation`` option."""


def p2_circle_scene() -> Scene:
    """P2 Fig. 1: the shipped circle of 15 bricks (inner diameter 1.80 m), robot at the centre."""
    return load_shipped("p2-circle/circle")


def _scene_arg(scene: Scene | str | Path | None) -> Scene:
    if scene is None:
        return p2_circle_scene()
    if isinstance(scene, Scene):
        return scene
    if isinstance(scene, str | Path):
        path = Path(scene)
        if path.exists():
            return load_scene(path)
        try:
            return load_shipped(str(scene))
        except SceneError:
            return load_scene(path)  # neither: report the missing file
    raise ConfigError(
        f"OmniRobotEnv: option 'scene' = {scene!r}; allowed: a Scene, a scene file path, a "
        "shipped scene name such as 'p1-train/train-1', or None"
    )


class OmniRobotEnv(gym.Env):
    """The Pioneer 2-AT with an omnidirectional camera among red bricks (P1, P2).

    ## Description
    The robot of P1 §3.1 and P2 §2.1 stands in a scene of bricks (DESIGN.md's scene files).
    Each step runs one 2 s interval at the commanded wheel speeds (plus the robot's speed
    noise, P1 §5), stops at a contact with a brick or the border, and takes a picture with the
    catadioptric camera (:class:`~anticipation.world.omnicam.OmniCamera`). There is no task:
    the env serves random exploration and the execution of planned movements.

    ## Action Space
    ``Box(-max_speed, max_speed, (2,), float32)``: the wheel speeds ``(vL, vR)`` in mm/s
    (default bound 60 mm/s, the range of P1's and P2's training data).

    ## Observation Space
    Chosen with ``observation``:

    | observation   | space                                 | meaning                        |
    |---------------|---------------------------------------|--------------------------------|
    | ``"rgb"``     | ``Box(0, 255, (240, 240, 3), uint8)`` | camera image (mirror reversed) |
    | ``"retina"``  | ``Box(0, 1, (40, 40), float32)``      | P1 §3.2 retina, 1 = obstacle   |
    | ``"sectors"`` | ``Box(0, d_max, (10,), float32)``     | P2 §2.4 distances (camera px)  |

    (shapes for the default camera; ``d_max`` is the image diagonal.)

    ## Rewards
    0 per step, -1 on the step that touches an obstacle (the papers' exploration avoids
    contact; there is no other goal).

    ## Starting State
    The scene's robot pose, or ``options={"pose": (x, y, heading_rad)}`` in :meth:`reset`
    (validated against the scene by :class:`~anticipation.world.pioneer.PioneerWorld`).

    ## Episode End
    Terminated when the robot touches a brick or the border; truncated after
    ``max_episode_steps`` steps (default 100).

    ## Arguments
    ``scene`` (a :class:`Scene`, a path to a scene YAML file, a shipped scene's name such as
    ``"p1-train/train-1"``, or ``None`` for :func:`p2_circle_scene`), ``observation`` (default
    ``"retina"``), ``camera`` (default ``OmniCamera()``; for ``"sectors"`` P2's camera,
    :func:`~anticipation.sensing.sectors.p2_camera`, the one P2's models are trained with),
    ``max_speed_mm_s`` (60),
    ``speed_noise_mm_s`` (6, P1 §5), ``dt`` (2 s, P1 §3.1), ``max_episode_steps`` (100),
    ``render_mode`` (``None`` or ``"rgb_array"``). Actions outside the bounds are clipped.

    The info dict holds the ground-truth ``pose`` ``(x, y, heading)`` (evaluation only), the
    ``executed`` wheel speeds and ``contact_with`` (``None``, ``"bricks[k]"`` or
    ``"border"``). All randomness (speed noise, sensor noise) comes from ``self.np_random``.

    ## Version History
    * v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 1}

    def __init__(
        self,
        scene: Scene | str | Path | None = None,
        observation: str = "retina",
        camera: OmniCamera | None = None,
        max_speed_mm_s: float = 60.0,
        speed_noise_mm_s: float = 6.0,
        dt: float = INTERVAL_S,
        max_episode_steps: int = 100,
        render_mode: str | None = None,
    ) -> None:
        if observation not in OBSERVATIONS:
            raise ConfigError(
                f"OmniRobotEnv: option 'observation' = {observation!r}; allowed: "
                + ", ".join(OBSERVATIONS)
            )
        if render_mode not in (None, "rgb_array"):
            raise ConfigError(
                f"OmniRobotEnv: option 'render_mode' = {render_mode!r}; allowed: None, 'rgb_array'"
            )
        for name, value, low in (
            ("max_speed_mm_s", max_speed_mm_s, 0.0),
            ("speed_noise_mm_s", speed_noise_mm_s, -1e-12),
            ("dt", dt, 0.0),
        ):
            if not isinstance(value, int | float) or not math.isfinite(value) or value <= low:
                raise ConfigError(
                    f"OmniRobotEnv: option {name!r} = {value!r}; allowed: a finite number "
                    + ("> 0" if low == 0.0 else ">= 0")
                )
        if not isinstance(max_episode_steps, int) or max_episode_steps < 1:
            raise ConfigError(
                f"OmniRobotEnv: option 'max_episode_steps' = {max_episode_steps!r}; "
                "allowed: an int >= 1"
            )
        self.scene = _scene_arg(scene)
        self.observation = observation
        if camera is None:
            # P2's robot (sectors) carries its own camera; see anticipation.sensing.sectors
            from anticipation.sensing.sectors import p2_camera

            camera = p2_camera() if observation == "sectors" else OmniCamera()
        self.camera = camera
        self.max_speed_mm_s = float(max_speed_mm_s)
        self.speed_noise_mm_s = float(speed_noise_mm_s)
        self.dt = float(dt)
        self.max_episode_steps = max_episode_steps
        self.render_mode = render_mode

        self.action_space = spaces.Box(
            -self.max_speed_mm_s, self.max_speed_mm_s, shape=(2,), dtype=np.float32
        )
        h, w = self.camera.image_size
        if observation == "rgb":
            self.observation_space = spaces.Box(0, 255, shape=(h, w, 3), dtype=np.uint8)
            self._sense = None
        elif observation == "retina":
            from anticipation.sensing.retina import Retina

            self._sense = Retina(self.camera)
            n = self._sense.size
            self.observation_space = spaces.Box(0.0, 1.0, shape=(n, n), dtype=np.float32)
        else:
            from anticipation.sensing.sectors import N_SECTORS, SectorSensor

            self._sense = SectorSensor(self.camera)
            d_max = float(math.hypot(h, w))
            self.observation_space = spaces.Box(0.0, d_max, shape=(N_SECTORS,), dtype=np.float32)
        self._world: PioneerWorld | None = None
        self._steps = 0
        self._last_rgb: np.ndarray | None = None

    def _observe(self) -> np.ndarray:
        rgb = self._world.observe()
        self._last_rgb = rgb
        return rgb if self._sense is None else self._sense.process(rgb)

    def _info(self, executed=(0.0, 0.0), contact_with=None) -> dict[str, Any]:
        p = self._world.pose
        return {
            "pose": np.array([p.x, p.y, p.heading]),
            "executed": np.asarray(executed, dtype=float),
            "contact_with": contact_with,
        }

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode at the scene's pose (or ``options["pose"]``); ``(obs, info)``."""
        super().reset(seed=seed)
        # the world draws speed and camera noise from this env's generator (Gymnasium's rule)
        self._world = PioneerWorld(
            self.scene, self.camera, seed=self.np_random, speed_noise_mm_s=self.speed_noise_mm_s
        )
        if options and options.get("pose") is not None:
            x, y, heading = (float(v) for v in options["pose"])
            self._world.reset(Pose(x, y, heading))
        self._steps = 0
        return self._observe(), self._info()

    def step(self, action):
        """Run one interval at wheel speeds ``action = (vL, vR)`` (mm/s); Gymnasium's 5-tuple."""
        if self._world is None:
            raise gym.error.ResetNeeded("OmniRobotEnv: call reset() before step()")
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (2,) or not np.isfinite(a).all():
            raise ConfigError(
                f"OmniRobotEnv.step: action {action!r}; allowed: 2 finite wheel speeds (mm/s) "
                f"in [-{self.max_speed_mm_s:g}, {self.max_speed_mm_s:g}]"
            )
        a = np.clip(a, -self.max_speed_mm_s, self.max_speed_mm_s)
        result = self._world.step(float(a[0]), float(a[1]), self.dt)
        self._steps += 1
        obs = self._observe()
        terminated = bool(result.contact)
        truncated = self._steps >= self.max_episode_steps and not terminated
        reward = -1.0 if terminated else 0.0
        return obs, reward, terminated, truncated, self._info(result.executed, result.contact_with)

    def render(self):
        """The last camera image (``render_mode="rgb_array"``), uint8 ``(H, W, 3)``."""
        if self.render_mode == "rgb_array":
            return None if self._last_rgb is None else self._last_rgb.copy()
        return None


def register_envs() -> None:
    """Register ``OmniRobot-v0`` and ``NaoHead-v0`` with Gymnasium (idempotent)."""
    if "OmniRobot-v0" not in gym.registry:
        gym.register(id="OmniRobot-v0", entry_point="anticipation.world.envs:OmniRobotEnv")
    if "NaoHead-v0" not in gym.registry:
        gym.register(id="NaoHead-v0", entry_point="anticipation.world.head_env:NaoHeadEnv")


register_envs()
