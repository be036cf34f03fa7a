"""Mental rotation: is the robot standing in the centre of the circle (P2 §2.7, §3.3)?

From one observation the robot *imagines* five 2 s turns on the spot to the left
(``v_L, v_R = −40, 40`` mm/s) and, again from the observation, five to the right
(``40, −40``); five steps at this speed turn it by about 72°. The frontal sector's value of the
observation and of the ten predictions (11 values) are compared: if their variance is below
1 px², the distance to the obstacles is the same in every direction looked at, which in a full
circle happens only at its centre. Nothing is executed; only the chain of forward models runs.

The camera sits 12 cm in front of the rotation axis, so the sector values change under a
rotation even at the centre; the rule works because the sector distances are measured from the
robot's centre, and the forward model has learned how a turn changes them.

Example:
    >>> import numpy as np
    >>> center_rule(np.full(11, 60.0)), center_rule(np.arange(11.0))
    (True, False)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from anticipation.errors import ConfigError
from anticipation.simulate.chain import Chain, ForwardModel

N_STEPS = 5
"""Simulated rotation steps in each direction (P2 §2.7)."""
TURN_SPEED = 40.0
"""Wheel speed magnitude of the simulated turns, mm/s (P2 §2.7)."""
VARIANCE_THRESHOLD = 1.0
"""Largest variance of the 11 frontal values still judged "same distance", px² (P2 §2.7)."""


def rotation_commands(n_steps: int = N_STEPS, speed: float = TURN_SPEED) -> np.ndarray:
    """The two imagined sequences [2, n_steps, 2] mm/s: left ``(−v, v)``, right ``(v, −v)``."""
    if not (isinstance(n_steps, int) and n_steps >= 1):
        raise ConfigError(f"n_steps must be an int >= 1; got {n_steps!r}")
    if not (np.isfinite(speed) and speed > 0):
        raise ConfigError(f"speed must be a positive number of mm/s; got {speed!r}")
    left = np.tile([-speed, speed], (n_steps, 1))
    return np.stack([left, -left]).astype(np.float64)


def center_rule(values: Any, threshold: float = VARIANCE_THRESHOLD) -> Any:
    """The decision of P2 §2.7 on frontal-sector values.

    Args:
        values: [..., 11] frontal-sector values in px (any number of values works).
        threshold: variance limit, px² (default 1).

    Returns:
        ``True`` where the (population, ``ddof=0``) variance over the last axis is below
        ``threshold``; a bool for one set of values, else a bool array of the leading shape.
    """
    var = np.var(np.asarray(values, dtype=np.float64), axis=-1)
    out = var < threshold
    return bool(out) if np.ndim(out) == 0 else out


@dataclass(frozen=True)
class CenterJudgment:
    """The verdict of :func:`judge_center` for one or more observations.

    Attributes:
        is_center: [B] bool.
        variance: [B] variance of the frontal values, px².
        frontal: [B, 2 n_steps + 1] frontal values, ordered from the fifth right turn through
            the observation (middle) to the fifth left turn.
        predicted_left, predicted_right: [B, n_steps + 1, D] the two imagined rotations (index 0
            is the observation).
    """

    is_center: np.ndarray
    variance: np.ndarray
    frontal: np.ndarray
    predicted_left: np.ndarray
    predicted_right: np.ndarray


def judge_center(
    model: ForwardModel | Chain,
    sensors: Any,
    *,
    front_sector: int,
    n_steps: int = N_STEPS,
    speed: float = TURN_SPEED,
    threshold: float = VARIANCE_THRESHOLD,
) -> CenterJudgment:
    """Simulate the two rotations from each observation and apply :func:`center_rule`.

    Args:
        model: a forward model (wrapped in a :class:`Chain`) or a chain.
        sensors: observation(s) [D] or [B, D] px.
        front_sector: index of the sector centred on the robot's heading.
        n_steps: steps per direction (P2: 5).
        speed: turn wheel-speed magnitude, mm/s (P2: 40).
        threshold: variance limit, px² (P2: 1).

    Returns:
        A :class:`CenterJudgment` with batch size ``B`` (1 for a single observation).
    """
    chain = model if isinstance(model, Chain) else Chain(model)
    s = np.asarray(sensors, dtype=np.float64)
    if s.ndim == 1:
        s = s[None]
    if s.ndim != 2:
        raise ConfigError(f"sensors must have shape (D,) or (B, D); got {s.shape}")
    if not (isinstance(front_sector, int | np.integer) and 0 <= front_sector < s.shape[1]):
        raise ConfigError(
            f"front_sector must be an int in [0, {s.shape[1] - 1}]; got {front_sector!r}"
        )
    batch = s.shape[0]
    left_cmd, right_cmd = rotation_commands(n_steps, speed)
    both = np.concatenate(
        [
            np.broadcast_to(left_cmd, (batch, n_steps, 2)),
            np.broadcast_to(right_cmd, (batch, n_steps, 2)),
        ]
    )
    pred = np.asarray(chain.rollout(np.concatenate([s, s]), both))
    left, right = pred[:batch], pred[batch:]
    frontal = np.concatenate(
        [right[:, :0:-1, front_sector], s[:, front_sector, None], left[:, 1:, front_sector]],
        axis=1,
    )
    var = np.var(frontal, axis=1)
    return CenterJudgment(var < threshold, var, frontal, left, right)
