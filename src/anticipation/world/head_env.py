"""``NaoHead-v0``: the P3 head world as a Gymnasium environment.

Registered, with ``max_episode_steps`` = :data:`MAX_EPISODE_STEPS` (enforced by Gymnasium's
``TimeLimit``), when this module or :mod:`anticipation.envs` is imported, so both
``gym.make("anticipation.world.head_env:NaoHead-v0")`` and
``gym.make("anticipation.envs:NaoHead-v0")`` work.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from anticipation.errors import ConfigError
from anticipation.world.head import (
    DT_S,
    HOME_JOINTS_RAD,
    PITCH_LIMITS_RAD,
    SAMPLE_RATE_HZ,
    YAW_LIMITS_RAD,
    CupMotion,
    HeadCamera,
    HeadServo,
    HeadWorld,
    Sheet,
    denormalise_joints,
    normalise_joints,
    random_cup_position,
)

MAX_EPISODE_STEPS = 300
"""Steps of a ``NaoHead-v0`` episode (the registration's ``max_episode_steps``, 300 / 7 Hz)."""


def random_motion(
    rng: np.random.Generator, duration_s: float, after: CupMotion | None = None
) -> CupMotion:
    """A random cup trajectory: rests, fast jumps and smooth moves between random positions.

    Each segment is drawn independently: a rest of 1–3 s, then either a fast jump (0.15–0.3 s)
    or a smooth move (1–3 s) to a new :func:`random_cup_position`.

    Args:
        rng: the generator.
        duration_s: draw segments until this time (s).
        after: continue this trajectory from its last waypoint (``None``: start anew at 0 s).
    """
    if after is None:
        times, pos = [0.0], [random_cup_position(rng)]
    else:
        times, pos = list(after.times), list(after.positions)
    t = times[-1]
    while t < duration_s:
        t += rng.uniform(1.0, 3.0)
        times.append(t)
        pos.append(pos[-1])
        t += rng.uniform(0.15, 0.3) if rng.random() < 0.5 else rng.uniform(1.0, 3.0)
        times.append(t)
        pos.append(random_cup_position(rng))
    return CupMotion(np.array(times), np.array(pos))


def _joints(value: Any, what: str, *, clip: bool = True) -> np.ndarray:
    """``value`` as 2 finite normalised joint positions; else ConfigError.

    With ``clip`` (actions, Gymnasium's ``Box`` rule) values outside [0, 1] are clipped to it;
    without (a start position) they are refused, naming the joint, its value and the range.
    """
    try:
        p = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        p = None
    allowed = "2 finite numbers (yaw, pitch), normalised to [0, 1]"
    if p is None or p.shape != (2,) or not np.isfinite(p).all():
        text = repr(value)
        text = text if len(text) <= 80 else text[:77] + "..."
        rule = " (values outside are clipped)" if clip else ""
        raise ConfigError(f"NaoHeadEnv.{what} = {text}; allowed: {allowed}{rule}")
    if clip:
        return np.clip(p, 0.0, 1.0)
    bad = [f"{name} {v:g}" for name, v in zip(("yaw", "pitch"), p, strict=True) if not 0 <= v <= 1]
    if bad:
        yaw, pitch = (np.degrees(lim) for lim in (YAW_LIMITS_RAD, PITCH_LIMITS_RAD))
        raise ConfigError(
            f"NaoHeadEnv.{what} = [{p[0]:g}, {p[1]:g}]: {' and '.join(bad)} outside [0, 1]; "
            f"allowed: {allowed} (0 … 1 is yaw {yaw[0]:g}° … {yaw[1]:g}°, pitch "
            f"{pitch[0]:g}° … {pitch[1]:g}°)"
        )
    return p


class NaoHeadEnv(gym.Env):
    """A NAO head that looks at a green cup moving in front of it (P3).

    ## Description
    The head of a NAO humanoid (yaw and pitch joints) with its top camera (60.9° x 47.6°,
    640 x 480 geometry, rendered at ``render_scale``) sees a green cup that rests, jumps and
    moves in 3-D in front of it, optionally behind a sheet of paper. See
    :mod:`anticipation.world.head` for frames, the camera model and the joint speed model.

    ## Action space
    ``Box(0, 1, (2,), float32)``: the new commanded joint positions (yaw, pitch), normalised
    to [0, 1] over yaw [-119.5°, 119.5°] and pitch [-38.5°, 29.5°] (positive pitch looks down).
    The joints move toward the command with a limited speed; they need not reach it in one step.
    Following Gymnasium's ``Box`` convention for continuous controls, a finite command outside
    [0, 1] is clipped to the box; a NaN or infinite command, or one that is not 2 numbers, is
    refused with :class:`~anticipation.errors.ConfigError` (a ``ValueError``) and leaves the
    world as it was (a NaN command would otherwise leave the joints NaN for good).

    ## Observation space
    ``Dict``:

    | key      | type                                  | meaning                                  |
    |----------|---------------------------------------|------------------------------------------|
    | "image"  | ``Box(0, 255, (rows, cols, 3), uint8)`` | camera image (default 120 x 160)       |
    | "joints" | ``Box(0, 1, (2,), float32)``          | joint readings (yaw, pitch), normalised  |

    Nothing else about the world is observed; ground truth is in ``info`` for evaluation only.

    ## Rewards
    ``-e_v`` with ``e_v = ||(0.5, 0.5) - v_true||``, the distance of the cup centre's true
    projection from the image centre (normalised units; computed from ground truth, clipped
    to 2 when the cup is behind the camera): a tracking task. Controllers in this library do not
    use it.

    ## Starting state
    Head at home (yaw 0, pitch 0, at rest), time 0; the cup on a random trajectory
    (:func:`random_motion`) unless ``options["motion"]`` gives one.

    ## Episode end
    No termination. Steps last 1/7 s (7 Hz, P3 §III-A); truncated by Gymnasium's ``TimeLimit``
    after the registration's :data:`MAX_EPISODE_STEPS` (300) steps, or
    ``gym.make(..., max_episode_steps=N)``; an env built directly truncates only with its own
    ``max_steps``. A random cup trajectory is drawn for :data:`MAX_EPISODE_STEPS` steps (or
    ``max_steps``) and extended while a longer episode runs.

    ## Arguments
    ``render_mode`` (``None`` or ``"rgb_array"``: the camera image), ``max_steps`` (``None``:
    no limit of the env's own),
    ``render_scale`` (0.25), ``image_noise`` (0.01), ``fraction_max_speed`` (0.15),
    ``sheet`` (a :class:`~anticipation.world.head.Sheet` or ``None``).
    ``reset(options=...)`` accepts ``"motion"`` (a :class:`CupMotion`), ``"sheet"``
    (a :class:`Sheet` or ``None``) and ``"joints"`` (the normalised start position: 2 finite
    numbers in [0, 1]; unlike an action, a start position outside the joint range is refused
    with :class:`~anticipation.errors.ConfigError` naming the joint, its value and the range,
    as is a NaN, infinite or misshapen one).

    ## Info
    ``t`` (s), ``cup`` (3,) m, ``cup_image`` (2,) true normalised projection, ``joints_rad``,
    ``occluded`` (bool).

    ## Version History
    * v0: initial version; the episode length moved to the registration (``TimeLimit``,
      issue 18): ``gym.make`` episodes are unchanged.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": SAMPLE_RATE_HZ}

    def __init__(
        self,
        render_mode: str | None = None,
        max_steps: int | None = None,
        render_scale: float = 0.25,
        image_noise: float = 0.01,
        fraction_max_speed: float = 0.15,
        sheet: Sheet | None = None,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise gym.error.Error(f"render_mode {render_mode!r} is not one of ['rgb_array']")
        self.render_mode = render_mode
        if max_steps is not None and (
            isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 1
        ):
            raise ConfigError(
                f"NaoHeadEnv: option 'max_steps' = {max_steps!r}; allowed: an int >= 1 or None"
            )
        self.max_steps = max_steps
        self._sheet = sheet
        self._camera = HeadCamera(render_scale=render_scale)
        self._image_noise = float(image_noise)
        self._servo = HeadServo(fraction_max_speed=fraction_max_speed)
        rows, cols = self._camera.render_shape
        self.action_space = spaces.Box(0.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = spaces.Dict(
            {
                "image": spaces.Box(0, 255, shape=(rows, cols, 3), dtype=np.uint8),
                "joints": spaces.Box(0.0, 1.0, shape=(2,), dtype=np.float32),
            }
        )
        self._world: HeadWorld | None = None
        self._image: np.ndarray | None = None
        self._steps = 0
        self._random_motion = False

    def _obs(self) -> dict[str, np.ndarray]:
        self._image = self._world.observe()
        return {"image": self._image, "joints": self._world.joints().astype(np.float32)}

    def _info(self) -> dict[str, Any]:
        return self._world.ground_truth()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode (see the class docstring for ``options``)."""
        options = options or {}
        start = options.get("joints")
        if start is not None:  # checked first: a refused start leaves the env as it was
            start = denormalise_joints(_joints(start, "reset: option 'joints'", clip=False))
        super().reset(seed=seed)
        motion = options.get("motion")
        self._random_motion = motion is None
        if motion is None:
            steps = MAX_EPISODE_STEPS if self.max_steps is None else self.max_steps
            motion = random_motion(self.np_random, (steps + 1) * DT_S)
        sheet = options.get("sheet", self._sheet)
        self._world = HeadWorld(
            motion=motion,
            sheet=sheet,
            camera=self._camera,
            servo=self._servo,
            image_noise=self._image_noise,
            seed=self.np_random,
        )
        self._world.reset(HOME_JOINTS_RAD if start is None else start)
        self._steps = 0
        return self._obs(), self._info()

    def step(self, action):
        """Command new normalised joint positions and advance 1/7 s."""
        if self._world is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        self._world.command(_joints(action, "step: action"))
        world = self._world
        if self._random_motion and world.t + 2 * DT_S > world.motion.duration:
            # a longer episode than the trajectory was drawn for (a TimeLimit above 300 steps)
            world.motion = random_motion(
                self.np_random, world.t + (MAX_EPISODE_STEPS + 1) * DT_S, after=world.motion
            )
        world.step(DT_S)
        self._steps += 1
        obs = self._obs()
        info = self._info()
        v = info["cup_image"]
        err = float(np.linalg.norm(v - 0.5)) if np.all(np.isfinite(v)) else 2.0
        reward = -min(err, 2.0)
        truncated = self.max_steps is not None and self._steps >= self.max_steps
        return obs, reward, False, truncated, info

    def render(self):
        """The current camera image (``render_mode="rgb_array"``), uint8 (rows, cols, 3)."""
        if self.render_mode == "rgb_array" and self._image is not None:
            return self._image.copy()
        return None

    @property
    def world(self) -> HeadWorld:
        """The underlying world (ground truth: for evaluation and scripted experiments)."""
        if self._world is None:
            raise gym.error.ResetNeeded("call reset() first")
        return self._world


def register_nao_head() -> None:
    """Register ``NaoHead-v0`` with Gymnasium (idempotent), ``max_episode_steps`` 300."""
    if "NaoHead-v0" not in gym.registry:
        gym.register(
            id="NaoHead-v0",
            entry_point="anticipation.world.head_env:NaoHeadEnv",
            max_episode_steps=MAX_EPISODE_STEPS,
        )


register_nao_head()

__all__ = [
    "NaoHeadEnv",
    "random_motion",
    "normalise_joints",
    "register_nao_head",
    "MAX_EPISODE_STEPS",
]
