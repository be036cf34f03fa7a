"""P3's closed loop: track (or evade) a visual feature with the predictive action selector.

The loop of P3 §II-C and Algorithm 1, as the robot runs it at 7 Hz. Each cycle:

1. read the camera image and the joint readings ``p_in`` from the robot (:class:`HeadRobot`);
2. extract the observed feature ``v_f^(obs)``, the centre of the largest green blob
   (:func:`~anticipation.sensing.blob.largest_blob_center`; ``(-1, -1)`` when nothing is seen);
3. get ``v_f`` from :class:`~anticipation.simulate.selector.FeatureSource`: the observation
   when seen, the feature predictor's output while the cup is lost (or ``None`` for the
   ``"stop"`` baseline, which then holds the joints);
4. run Algorithm 1 (:class:`~anticipation.simulate.selector.PredictiveActionSelector`) and send
   ``p_out``, clipped to the normalised joint range [0, 1].

The loop sees only what a real head gives (a camera image and joint readings in, joint
commands out): anything that knows the scene (a simulator's ground truth) stays with the caller,
which may score the logged observations against it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from anticipation.errors import ConfigError
from anticipation.models.ctrnn import CTRNN
from anticipation.sensing.blob import largest_blob_center
from anticipation.simulate.selector import V_GOAL, FeatureSource, PredictiveActionSelector

FEATURE_WINDOW = 8
"""Samples the feature predictor recognises when the cup is lost (P3 §II-B.2)."""

LOG_KEYS = ("v_obs", "v_used", "predicted", "c_opt", "joints", "command", "a_s")
"""The per-cycle arrays of :func:`run_episode`'s log, in order (``e_obs`` follows them)."""


class HeadRobot(Protocol):
    """What the loop needs from a pan-tilt head: a real NAO, a simulator or a recording.

    A cycle calls :meth:`observe` once, then :meth:`command` once.
    """

    def observe(self) -> tuple[np.ndarray, np.ndarray]:
        """The current camera image ``(H, W, 3)`` (uint8 RGB) and joint readings ``(2,)``.

        Joint readings are (yaw, pitch), normalised to [0, 1] over the joints' ranges.
        """

    def command(self, joints: np.ndarray) -> None:
        """Send new joint positions ``(2,)``, normalised to [0, 1]; the head moves one cycle."""


@dataclass
class P3Models:
    """P3's two trained predictors and the directory they were loaded from.

    Attributes:
        self_motion: the self-motion predictor (4 I/O units: visual change and joints).
        feature: the visual feature predictor (2 I/O units: the blob centre).
        directory: holds ``self_motion/`` and ``feature/``, two CTRNN model directories.
    """

    self_motion: CTRNN
    feature: CTRNN
    directory: Path

    @classmethod
    def load(cls, directory: str | Path) -> P3Models:
        """Load both predictors from ``directory/self_motion`` and ``directory/feature``."""
        directory = Path(directory)
        return cls(
            CTRNN.load(directory / "self_motion"), CTRNN.load(directory / "feature"), directory
        )


def run_episode(
    models: P3Models,
    robot: HeadRobot,
    n_steps: int,
    mode: str = "predict",
    a_s_schedule: list[float] | np.ndarray | None = None,
    compensate: bool = True,
    window: int = FEATURE_WINDOW,
) -> dict[str, np.ndarray]:
    """Run the predictive action selector for ``n_steps`` cycles on ``robot``.

    Args:
        models: the trained predictors.
        robot: the head (see :class:`HeadRobot`); it must be ready (reset) before the call.
        n_steps: number of 7 Hz cycles, >= 1.
        mode: ``"predict"`` (P3: the predicted feature while the cup is lost), or a baseline
            (:class:`~anticipation.simulate.selector.FeatureSource`): ``"stop"`` (the head stops
            while the cup is lost), ``"hold"`` (the last observation held), ``"velocity"``
            (constant-velocity extrapolation).
        a_s_schedule: ``a_s`` per cycle, at least ``n_steps`` values (default: the selector's
            -1 throughout, tracking; +1 evades).
        compensate: self-motion compensation of the predicted feature.
        window: samples the feature predictor recognises when the cup is lost.

    Returns:
        Arrays over cycles: ``v_obs`` (T, 2) with (-1, -1) where not seen, ``v_used`` (T, 2)
        (NaN where the head stopped), ``predicted`` (T,) bool, ``c_opt`` (T,) (-1: stopped),
        ``joints`` (T, 2) normalised readings, ``command`` (T, 2) sent, ``a_s`` (T,), and
        ``e_obs`` (T,), the observed visual error ``||v_f^(obs) - v_goal||`` (NaN where not seen).

    Raises:
        ConfigError: ``n_steps`` < 1 or a schedule shorter than ``n_steps``.
    """
    if isinstance(n_steps, bool) or not isinstance(n_steps, int | np.integer) or n_steps < 1:
        raise ConfigError(f"run_episode: n_steps = {n_steps!r}; allowed: an int >= 1")
    if a_s_schedule is not None and len(a_s_schedule) < n_steps:
        raise ConfigError(
            f"run_episode: a_s_schedule has {len(a_s_schedule)} values; allowed: at least "
            f"n_steps = {n_steps}"
        )
    selector = PredictiveActionSelector(models.self_motion)
    source = FeatureSource(models.feature, window=window, mode=mode, compensate=compensate)
    log: dict[str, list] = {k: [] for k in LOG_KEYS}
    for k in range(n_steps):
        image, joints = robot.observe()
        p_in = np.asarray(joints).astype(float)
        v_obs = largest_blob_center(image)
        if a_s_schedule is not None:
            selector.a_s = float(a_s_schedule[k])
        v_f, predicted = source.update(v_obs)
        if v_f is None:
            p_out, c_opt = p_in, -1
            v_f = np.full(2, np.nan)
        else:
            sel = selector.select(p_in, v_f)
            p_out, c_opt = sel.p_out, sel.c_opt
            source.executed(selector.visual_effect(c_opt))
        command = np.clip(p_out, 0.0, 1.0)
        log["v_obs"].append(v_obs)
        log["v_used"].append(np.asarray(v_f, dtype=float))
        log["predicted"].append(predicted)
        log["c_opt"].append(c_opt)
        log["joints"].append(p_in)
        log["command"].append(command)
        log["a_s"].append(selector.a_s)
        robot.command(command)
    out = {k: np.asarray(v) for k, v in log.items()}
    seen = np.all(out["v_obs"] >= 0, axis=1)
    out["e_obs"] = np.where(seen, np.linalg.norm(out["v_obs"] - V_GOAL, axis=1), np.nan)
    return out


__all__ = ["FEATURE_WINDOW", "HeadRobot", "P3Models", "run_episode"]
