"""P3's predictive action selector (Algorithm 1) and its visual feature source (P3 §II-B, §II-C).

Each computation cycle (Algorithm 1):

1. For every context ``c`` of the self-motion predictor, recall its basic sequence ``s`` over
   ``M1`` steps, take the visual part ``v_s = s[M1][:2]`` (the pattern selector) and
   ``dv_s(c) = v_s - v_ref``; evaluate ``V(c) = || v_g + a_s * dv_s(c) + a_f * v_f ||`` (eq. 2).
2. Pick ``c_opt = argmin_c V(c)``; recall its sequence over ``M2`` steps, take the
   proprioceptive part ``p = s[M2][2:]`` and send ``p_out = p_in + (p - p_ref)``.

``v_ref`` and ``p_ref`` are the first sample ``s_0`` of the trained idle sequence. The recalled
sequences do not depend on the current state (the self-motion predictor is run from the stored
initial context states, exactly as in Algorithm 1); the current state enters through ``v_f`` in
``V`` and ``p_in`` in ``p_out``. ``a_s = a_f = -1`` makes ``V`` the predicted visual error and
gives tracking; ``a_s = +1`` gives evasion (P3 §III-B.5). Both are plain attributes and may be
changed between cycles.

``v_f`` is the observed blob centre when the cup is seen and the visual feature predictor's
output when it is lost (:class:`FeatureSource`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from anticipation.errors import ConfigError

V_GOAL = np.array([0.5, 0.5])
"""P3 §III-A: the goal is the middle of the field of view."""


class SequencePredictor(Protocol):
    """What the selector needs from a self-motion predictor (e.g. a fitted CTRNN)."""

    n_sequences_: int
    first_samples_: object

    def generate(self, contexts, n_steps: int, x0=None) -> np.ndarray:
        """(B,) context indices -> (B, n_steps + 1, D) recalled sequences."""


def pattern_selector(s: np.ndarray, m: str) -> np.ndarray:
    """P3 §II-B.3: the visual (``m = "v"``, first two entries) or proprioceptive part (``"p"``)."""
    if m == "v":
        return s[..., :2]
    if m == "p":
        return s[..., 2:]
    raise ConfigError(f"pattern_selector: 'm' is {m!r}; allowed 'v' or 'p'")


@dataclass
class Selection:
    """One cycle's result: new joints ``p_out`` (2,), ``c_opt`` and the values ``V`` (N_c,)."""

    p_out: np.ndarray
    c_opt: int
    values: np.ndarray


@dataclass
class PredictiveActionSelector:
    """Algorithm 1 of P3.

    Args:
        self_motion: the self-motion predictor (fitted CTRNN or anything with ``generate``).
        a_s: behaviour alteration of the self-motion term, default -1 (tracking).
        a_f: behaviour alteration of the feature term, default -1.
        m1: prediction length for ``dv_s``, default 4 (P3 §III-A).
        m2: prediction length for ``dp``, default 3 (P3 §III-A).
        v_goal: goal of the feature, default (0.5, 0.5).
        idle_index: context of the idle sequence whose first sample gives ``v_ref, p_ref``.
    """

    self_motion: SequencePredictor
    a_s: float = -1.0
    a_f: float = -1.0
    m1: int = 4
    m2: int = 3
    v_goal: np.ndarray = field(default_factory=lambda: V_GOAL.copy())
    idle_index: int = 0

    def __post_init__(self) -> None:
        for name in ("m1", "m2"):
            if int(getattr(self, name)) < 1:
                raise ConfigError(
                    f"PredictiveActionSelector: field {name!r} is {getattr(self, name)}; "
                    "allowed >= 1"
                )
        self._memo: dict[tuple, np.ndarray] = {}
        s0 = np.asarray(self.self_motion.first_samples_)[self.idle_index]
        self.v_ref = pattern_selector(s0, "v").astype(float)
        self.p_ref = pattern_selector(s0, "p").astype(float)

    @property
    def n_contexts(self) -> int:
        """N_c, the number of context indices of the self-motion predictor."""
        return int(self.self_motion.n_sequences_)

    def recall(self, contexts: tuple[int, ...], n_steps: int) -> np.ndarray:
        """``selfMotionPredictor(c)`` of Algorithm 1: the recalled sequences (B, n + 1, D).

        A recalled sequence depends only on the context and the length (it is generated from
        the stored initial context state), so each one is generated once and memoised; this
        changes no result of Algorithm 1.
        """
        key = (tuple(int(c) for c in contexts), int(n_steps))
        if key not in self._memo:
            self._memo[key] = np.asarray(self.self_motion.generate(np.array(key[0]), key[1]))
        return self._memo[key]

    def values(self, v_f: np.ndarray) -> np.ndarray:
        """``V(c)`` for every context ``c``, shape (N_c,) (first loop of Algorithm 1)."""
        n_c = self.n_contexts
        s = self.recall(tuple(range(n_c)), self.m1)[:, self.m1]
        dv = pattern_selector(s, "v") - self.v_ref
        return np.linalg.norm(
            np.asarray(self.v_goal) + self.a_s * dv + self.a_f * np.asarray(v_f), axis=1
        )

    def visual_effect(self, c: int, n_steps: int | None = None) -> np.ndarray:
        """Predicted visual change ``v_s(c, n) - v_ref`` (2,) of context ``c`` (default n = M2)."""
        n = self.m2 if n_steps is None else int(n_steps)
        s = self.recall((int(c),), n)[0, n]
        return pattern_selector(s, "v") - self.v_ref

    def select(self, p_in: np.ndarray, v_f: np.ndarray) -> Selection:
        """One computation cycle.

        Args:
            p_in: (2,) current normalised joint positions.
            v_f: (2,) observed or predicted feature in normalised image coordinates.

        Returns:
            The new joint positions, the chosen context and all values.
        """
        vals = self.values(v_f)
        c_opt = int(np.argmin(vals))
        s = self.recall((c_opt,), self.m2)[0, self.m2]
        dp = pattern_selector(s, "p") - self.p_ref
        return Selection(np.asarray(p_in, dtype=float) + dp, c_opt, vals)


class FeaturePredictor(Protocol):
    """What :class:`FeatureSource` needs (e.g. a fitted 2-unit CTRNN)."""

    def predict_ahead(self, observations, n_ahead: int, mask=None) -> np.ndarray:
        """(B, K, 2) windows -> (B, n_ahead, 2) predictions."""


MODES = ("predict", "stop", "hold", "velocity")
"""The modes of :class:`FeatureSource`: P3's prediction and three baselines."""


def extrapolate(window: np.ndarray, n_ahead: int, mode: str) -> np.ndarray:
    """A fixed-rule prediction ``(n_ahead, 2)`` from observed samples ``window`` ``(K, 2)``.

    ``"hold"``: the last sample repeated. ``"velocity"``: the last sample plus ``k`` times the
    slope of the least-squares line through the window (per sample), clipped to ``[0, 1]``.

    Example:
        >>> extrapolate(np.array([[0.1, 0.5], [0.2, 0.5], [0.3, 0.5]]), 2, "velocity").round(3)
        array([[0.4, 0.5],
               [0.5, 0.5]])
    """
    window = np.asarray(window, dtype=float)
    last = window[-1]
    if mode == "hold":
        return np.tile(last, (n_ahead, 1))
    if mode != "velocity":
        raise ConfigError(f"extrapolate: 'mode' is {mode!r}; allowed 'hold', 'velocity'")
    t = np.arange(len(window), dtype=float)
    t -= t.mean()
    slope = (t[:, None] * (window - window.mean(axis=0))).sum(axis=0) / np.sum(t**2)
    k = np.arange(1, n_ahead + 1, dtype=float)[:, None]
    return np.clip(last + k * slope, 0.0, 1.0)


@dataclass
class FeatureSource:
    """``v_f`` for the selector: observed when seen, predicted when lost (P3 §II-B.2, Fig. 7).

    When the feature is lost, the visual feature predictor recognises the last ``window``
    observed samples (fitting its initial context state) once, and its prediction 1, 2, ...
    steps past the window is used at the 1st, 2nd, ... lost cycle, up to ``horizon`` steps
    (held afterwards).

    Self-motion compensation (``compensate=True``, the default): the feature predictor was
    trained with the head at rest, but while tracking the head moves. The caller reports, after
    each cycle, the visual change its command is predicted to cause (:meth:`executed`; the
    self-motion predictor's ``v_s(c_opt, M2) - v_ref``, see
    :meth:`PredictiveActionSelector.visual_effect`). The observed window is then expressed as if
    the head had stayed at rest (each sample minus the predicted effect of the moves since the
    window began), the CTRNN predicts the cup in that frame, and the predicted effect of every
    move since the window began is added back. This combines the two learned predictors only;
    no camera model or Jacobian is used. With ``compensate=False`` the window is fed as
    observed (the literal reading of P3).

    With ``mode="stop"`` the caller gets ``None`` while the feature is lost and stops the
    head: the "traditional" baseline of P3 §III-B.4. Two more baselines replace the learned
    predictor by a fixed rule on the same rest-frame window (and the same self-motion
    compensation, so that only the prediction differs): ``mode="hold"`` keeps the last
    observation (the cup stays where it was last seen) and ``mode="velocity"`` extrapolates it
    at constant velocity, the slope of a least-squares line through the window, clipped to the
    image ``[0, 1]``. Neither needs a predictor.

    Args:
        predictor: the visual feature predictor, or ``None`` (then as ``mode="stop"`` unless
            the mode is ``"hold"`` or ``"velocity"``).
        window: number of last observed samples recognised, default 8.
        horizon: longest prediction (samples), default 30.
        mode: ``"predict"`` (P3), or a baseline: ``"stop"``, ``"hold"``, ``"velocity"``.
        compensate: self-motion compensation of the window and the prediction, default True.
    """

    predictor: FeaturePredictor | None = None
    window: int = 8
    horizon: int = 30
    mode: str = "predict"
    compensate: bool = True

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ConfigError(
                f"FeatureSource: field 'mode' is {self.mode!r}; allowed "
                + ", ".join(repr(m) for m in MODES)
            )
        if self.window < 2:
            raise ConfigError(f"FeatureSource: field 'window' is {self.window}; allowed >= 2")
        self.reset()

    def reset(self) -> None:
        """Forget the observation history."""
        self._history: list[tuple[np.ndarray, np.ndarray]] = []
        self._offset = np.zeros(2)
        self._prediction: np.ndarray | None = None
        self._ref = np.zeros(2)
        self._lost_for = 0

    @property
    def lost_for(self) -> int:
        """Number of consecutive cycles without an observation."""
        return self._lost_for

    def executed(self, dv: np.ndarray) -> None:
        """Report the predicted visual effect ``(2,)`` of the command just sent (0 if none)."""
        if self.compensate:
            self._offset = self._offset + np.asarray(dv, dtype=float)

    def update(self, v_obs: np.ndarray) -> tuple[np.ndarray | None, bool]:
        """Take this cycle's observation ``(2,)`` (``(-1, -1)``: not seen).

        Returns:
            ``(v_f, predicted)``; ``v_f`` is ``None`` in ``"stop"`` mode while the feature is
            lost, and when fewer than two samples were ever observed.
        """
        v_obs = np.asarray(v_obs, dtype=float)
        if np.all(v_obs >= 0.0):
            self._history.append((v_obs, self._offset.copy()))
            self._history = self._history[-self.window :]
            self._prediction = None
            self._lost_for = 0
            return v_obs, False
        self._lost_for += 1
        rule = self.mode in ("hold", "velocity")
        if self.mode == "stop" or (self.predictor is None and not rule):
            return None, True
        if len(self._history) < 2:
            return None, True
        if self._prediction is None:
            obs = np.array([h[0] for h in self._history])
            off = np.array([h[1] for h in self._history])
            self._ref = off[0]
            rest_frame = np.clip(obs - (off - self._ref), 0.0, 1.0)
            if rule:
                self._prediction = extrapolate(rest_frame, self.horizon, self.mode)
            else:
                self._prediction = self.predictor.predict_ahead(rest_frame[None], self.horizon)[0]
        k = min(self._lost_for, self.horizon) - 1
        return self._prediction[k] + (self._offset - self._ref), True
