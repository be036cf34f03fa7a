"""Gymnasium environments of the project's worlds, seen through the robot's sensors.

They sit above ``sensing`` (an observation may be the retina or the sector distances) and
``world`` (the simulator), so neither of those imports them.

Importing this module registers ``OmniRobot-v0`` (:class:`OmniRobotEnv`, the Pioneer with its
omnidirectional camera, P1 and P2; episodes of :data:`MAX_EPISODE_STEPS` steps) and
``NaoHead-v0`` (:class:`~anticipation.world.head_env.NaoHeadEnv`, the NAO head of P3; importing
:mod:`anticipation.world.head_env` registers it too). The episode length is the registration's
``max_episode_steps``, enforced by Gymnasium's ``TimeLimit`` wrapper, so ``gym.make`` can change
it. Gymnasium's ``"module:id"`` form imports the defining module itself::

    import gymnasium as gym

    env = gym.make("anticipation.envs:OmniRobot-v0", observation="sectors",
                   max_episode_steps=150)
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(np.array([50.0, 50.0], np.float32))

    # actions in [-1, 1] (scaled to +-max_speed_mm_s), as stock RL libraries explore
    env = gym.make("anticipation.envs:OmniRobot-v0", normalised_actions=True)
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
from anticipation.world.scene import Pose, Scene, load_scene, load_shipped, p2_circle_scene

__all__ = ["OmniRobotEnv", "p2_circle_scene", "register_envs", "OBSERVATIONS", "MAX_EPISODE_STEPS"]

MAX_EPISODE_STEPS = 100
"""Steps of an ``OmniRobot-v0`` episode (the registration's ``max_episode_steps``)."""

OBSERVATIONS = ("rgb", "retina", "sectors")
"""Allowed values of :class:`OmniRobotEnv`'s ``observation`` option."""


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


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _pose_option(value: Any) -> Pose:
    """``options["pose"]`` as a finite :class:`Pose` ``(x, y, heading_rad)``; else ConfigError."""
    try:
        p = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        p = np.zeros(0)
    if p.shape != (3,) or not np.isfinite(p).all():
        raise ConfigError(
            f"OmniRobotEnv.reset: option 'pose' = {_short(value)}; allowed: 3 finite numbers "
            "(x m, y m, heading rad)"
        )
    return Pose(float(p[0]), float(p[1]), float(p[2]))


class OmniRobotEnv(gym.Env):
    """The Pioneer 2-AT with an omnidirectional camera among red bricks (P1, P2).

    ## Description
    The robot of P1 §3.1 and P2 §2.1 stands in a scene of bricks (a YAML scene file,
    ``docs/scenes.md``). Each step runs one 2 s interval at the commanded wheel speeds (plus
    the robot's speed noise, P1 §5), stops at a contact with a brick or the border, and takes a
    picture with the catadioptric camera (:class:`~anticipation.world.omnicam.OmniCamera`).
    There is no task: the env serves random exploration and the execution of planned movements.

    ## Action Space
    ``Box(-max_speed, max_speed, (2,), float32)``: the wheel speeds ``(vL, vR)`` in mm/s
    (default bound 60 mm/s, the range of P1's and P2's training data). With
    ``normalised_actions=True``: ``Box(-1, 1, (2,), float32)``, the wheel speeds divided by
    ``max_speed_mm_s`` (``1`` = full speed forward), the scale stock RL libraries explore at
    (a unit-variance Gaussian policy on the mm/s box commands about 1 mm/s).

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
    Terminated when the robot touches a brick or the border. Truncated by Gymnasium's
    ``TimeLimit`` after the registration's :data:`MAX_EPISODE_STEPS` (100) steps, or
    ``gym.make(..., max_episode_steps=N)``; an env built directly truncates only with its own
    ``max_episode_steps``.

    ## Arguments
    ``scene`` (a :class:`Scene`, a path to a scene YAML file, a shipped scene's name such as
    ``"p1-train/train-1"``, or ``None`` for :func:`p2_circle_scene`), ``observation`` (default
    ``"retina"``), ``camera`` (default ``OmniCamera()``; for ``"sectors"`` P2's camera,
    :func:`~anticipation.world.omnicam.p2_camera`, the one P2's models are trained with),
    ``max_speed_mm_s`` (60),
    ``speed_noise_mm_s`` (6, P1 §5), ``dt`` (2 s, P1 §3.1), ``max_episode_steps`` (``None``:
    no limit of the env's own, ``gym.make``'s ``TimeLimit`` ends episodes),
    ``normalised_actions`` (``False``), ``render_mode`` (``None`` or ``"rgb_array"``).
    Following Gymnasium's ``Box`` convention for continuous controls, finite actions outside
    the bounds are clipped to them; a NaN or infinite action (or one that is not 2 numbers) is
    refused with
    :class:`~anticipation.errors.ConfigError` (a ``ValueError``), as is a non-finite
    ``options["pose"]``, and the world is left as it was.

    The info dict holds the ground-truth ``pose`` ``(x, y, heading)`` (evaluation only), the
    ``executed`` wheel speeds and ``contact_with`` (``None``, ``"bricks[k]"`` or
    ``"border"``). All randomness (speed noise, sensor noise) comes from ``self.np_random``.

    ## Version History
    * v0: initial version; ``max_episode_steps`` moved to the registration (``TimeLimit``) and
      ``normalised_actions`` added (issue 18): ``gym.make`` episodes are unchanged.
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
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        normalised_actions: bool = False,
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
        if max_episode_steps is not None and (
            not isinstance(max_episode_steps, int)
            or isinstance(max_episode_steps, bool)
            or max_episode_steps < 1
        ):
            raise ConfigError(
                f"OmniRobotEnv: option 'max_episode_steps' = {max_episode_steps!r}; "
                "allowed: an int >= 1 or None"
            )
        if not isinstance(normalised_actions, bool):
            raise ConfigError(
                f"OmniRobotEnv: option 'normalised_actions' = {normalised_actions!r}; "
                "allowed: True or False"
            )
        self.scene = _scene_arg(scene)
        self.observation = observation
        if camera is None:
            # P2's robot (sectors) carries its own camera; see anticipation.sensing.sectors
            from anticipation.world.omnicam import p2_camera

            camera = p2_camera() if observation == "sectors" else OmniCamera()
        self.camera = camera
        self.max_speed_mm_s = float(max_speed_mm_s)
        self.speed_noise_mm_s = float(speed_noise_mm_s)
        self.dt = float(dt)
        self.max_episode_steps = max_episode_steps
        self.render_mode = render_mode
        self.normalised_actions = normalised_actions

        bound = 1.0 if normalised_actions else self.max_speed_mm_s
        self.action_space = spaces.Box(-bound, bound, shape=(2,), dtype=np.float32)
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
            self._world.reset(_pose_option(options["pose"]))
        self._steps = 0
        return self._observe(), self._info()

    def step(self, action):
        """Run one interval at wheel speeds ``action = (vL, vR)``; Gymnasium's 5-tuple.

        ``action`` is in mm/s, or in units of ``max_speed_mm_s`` with ``normalised_actions``.
        """
        if self._world is None:
            raise gym.error.ResetNeeded("OmniRobotEnv: call reset() before step()")
        try:
            a = np.asarray(action, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            a = np.zeros(0)
        if a.shape != (2,) or not np.isfinite(a).all():
            allowed = (
                "2 finite normalised wheel speeds in [-1, 1]"
                if self.normalised_actions
                else f"2 finite wheel speeds (mm/s) in [-{self.max_speed_mm_s:g}, "
                f"{self.max_speed_mm_s:g}]"
            )
            raise ConfigError(
                f"OmniRobotEnv.step: action {_short(action)}; allowed: {allowed} (finite values "
                "outside are clipped)"
            )
        if self.normalised_actions:
            a = np.clip(a, -1.0, 1.0) * self.max_speed_mm_s
        a = np.clip(a, -self.max_speed_mm_s, self.max_speed_mm_s)
        result = self._world.step(float(a[0]), float(a[1]), self.dt)
        self._steps += 1
        obs = self._observe()
        terminated = bool(result.contact)
        truncated = (
            self.max_episode_steps is not None
            and self._steps >= self.max_episode_steps
            and not terminated
        )
        reward = -1.0 if terminated else 0.0
        return obs, reward, terminated, truncated, self._info(result.executed, result.contact_with)

    def render(self):
        """The last camera image (``render_mode="rgb_array"``), uint8 ``(H, W, 3)``."""
        if self.render_mode == "rgb_array":
            return None if self._last_rgb is None else self._last_rgb.copy()
        return None


def register_envs() -> None:
    """Register ``OmniRobot-v0`` and ``NaoHead-v0`` with Gymnasium (idempotent).

    Each with its ``max_episode_steps`` (:data:`MAX_EPISODE_STEPS`; NaoHead:
    :data:`~anticipation.world.head_env.MAX_EPISODE_STEPS`), which ``gym.make`` enforces with
    ``TimeLimit`` and ``gym.make(..., max_episode_steps=N)`` overrides.
    """
    from anticipation.world.head_env import register_nao_head

    if "OmniRobot-v0" not in gym.registry:
        gym.register(
            id="OmniRobot-v0",
            entry_point="anticipation.envs:OmniRobotEnv",
            max_episode_steps=MAX_EPISODE_STEPS,
        )
    register_nao_head()


register_envs()
