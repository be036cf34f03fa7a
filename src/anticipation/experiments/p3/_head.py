"""The simulated NAO head as the closed loop's robot, and the ground truth that scores it.

:class:`SimulatedHead` adapts :class:`~anticipation.world.head_env.NaoHeadEnv` to the loop's
:class:`~anticipation.simulate.tracking.HeadRobot` (camera image and joint readings in, joint
commands out) and keeps the env's ``info`` (ground truth) apart, for evaluation only.
:func:`run_episode` runs the library's loop on it and adds the true visual error to the log.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from anticipation.simulate import tracking
from anticipation.simulate.selector import V_GOAL
from anticipation.simulate.tracking import P3Models
from anticipation.world.head import CupMotion
from anticipation.world.head_env import NaoHeadEnv


class SimulatedHead:
    """A :class:`~anticipation.world.head_env.NaoHeadEnv` episode seen as a head robot.

    Args:
        n_steps: the episode's cycles (the env's ``max_steps``).
        seed: seed of the world's noise.
        options: the env's ``reset`` options (``motion``, ``sheet``, ``joints``).

    Attributes:
        truth: the env's ``info`` after the reset and after every command (ground truth:
            evaluation only, never seen by the loop).
    """

    def __init__(self, n_steps: int, seed: int, options: dict[str, Any]):
        self.env = NaoHeadEnv(max_steps=n_steps)
        self._obs, info = self.env.reset(seed=seed, options=options)
        self.truth: list[dict[str, Any]] = [info]

    def observe(self) -> tuple[np.ndarray, np.ndarray]:
        """The camera image and the normalised joint readings."""
        return self._obs["image"], self._obs["joints"]

    def command(self, joints: np.ndarray) -> None:
        """Step the env with the commanded joints (normalised)."""
        self._obs, _, _, _, info = self.env.step(np.asarray(joints).astype(np.float32))
        self.truth.append(info)


def true_errors(v_true: np.ndarray) -> np.ndarray:
    """True visual error per cycle from the true projection ``(T, 2)``; 2 behind the camera."""
    vt = np.asarray(v_true, dtype=float)
    return np.where(
        np.all(np.isfinite(vt), axis=1), np.linalg.norm(np.nan_to_num(vt) - V_GOAL, axis=1), 2.0
    )


def run_episode(
    m: P3Models,
    motion: CupMotion,
    n_steps: int,
    seed: int,
    sheet=None,
    mode: str = "predict",
    a_s_schedule: list[float] | None = None,
    start_joints: np.ndarray | None = None,
    compensate: bool = True,
) -> dict[str, np.ndarray]:
    """Run the closed loop (:func:`anticipation.simulate.tracking.run_episode`) in the head world.

    Args:
        m: the trained predictors.
        motion: the cup's trajectory.
        n_steps: number of 7 Hz cycles.
        seed: seed of the world's noise.
        sheet: an occluding :class:`~anticipation.world.head.Sheet` or ``None``.
        mode: the feature source's mode (``"predict"``, ``"stop"``, ``"hold"``, ``"velocity"``).
        a_s_schedule: ``a_s`` per cycle (default -1 throughout: tracking).
        start_joints: normalised start joints (default home).
        compensate: self-motion compensation of the predicted feature.

    Returns:
        The loop's log (``v_obs``, ``v_used``, ``predicted``, ``c_opt``, ``joints``,
        ``command``, ``a_s``, ``e_obs``) and, from ground truth, for evaluation: ``v_true``
        (T, 2), the cup's true projection, and ``e_true`` (T,), the true visual error.
    """
    options: dict[str, Any] = {"motion": motion, "sheet": sheet}
    if start_joints is not None:
        options["joints"] = start_joints
    head = SimulatedHead(n_steps, seed, options)
    log = tracking.run_episode(
        m, head, n_steps, mode=mode, a_s_schedule=a_s_schedule, compensate=compensate
    )
    v_true = np.asarray([info["cup_image"] for info in head.truth[:n_steps]])
    out = {k: log[k] for k in tracking.LOG_KEYS}
    out |= {"v_true": v_true, "e_obs": log["e_obs"], "e_true": true_errors(v_true)}
    return out
