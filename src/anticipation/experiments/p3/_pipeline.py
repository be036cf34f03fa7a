"""Shared stages of P3's experiments, in one namespace (``from ... import _pipeline as P``).

* :mod:`._models`: the sizes per scale (:class:`P3Config`) and stage ``p3-models``
  (recordings and the two CTRNNs);
* :mod:`._head`: the simulated head as the loop's robot and the world-side
  :func:`run_episode` (the library's loop, :mod:`anticipation.simulate.tracking`, plus the
  ground truth that scores it);
* :mod:`._jumps`: the Fig. 4 interaction (stages ``p3-tracking``, ``p3-untaught``), shared
  by Figs. 4-6;
* :mod:`._scenarios`: the Fig. 7 occlusion and Fig. 8 switching trials.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from anticipation.experiments.p3._head import SimulatedHead, run_episode, true_errors
from anticipation.experiments.p3._jumps import (
    JUMP_DEG,
    UNTAUGHT_JUMP_DEG,
    jump_targets,
    jump_trial,
    tracking_runs,
    untaught_jump_runs,
)
from anticipation.experiments.p3._models import (
    SIZES,
    SM_STEP_DEG,
    P3Config,
    config_of,
    models,
    scale_note,
    sizes,
    stages,
    training_summary,
)
from anticipation.experiments.p3._scenarios import (
    OCCLUSION_MODES,
    SWITCH_STEPS,
    longest_loss,
    occlusion_setup,
    occlusion_trial,
    switch_trial,
)
from anticipation.sensing.blob import is_seen
from anticipation.simulate.selector import PredictiveActionSelector
from anticipation.simulate.tracking import FEATURE_WINDOW, P3Models


def seen_mask(v_obs: np.ndarray) -> np.ndarray:
    """(T,) True where the blob was seen."""
    return np.array([is_seen(v) for v in v_obs])


def pyplot() -> Any:
    """Matplotlib's pyplot on the non-interactive Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def self_motion_offsets(m: P3Models, c_opt: np.ndarray) -> np.ndarray:
    """Cumulative predicted visual effect of the executed commands, (T + 1, 2).

    ``S[k]`` is the sum over cycles ``i < k`` of ``v_s(c_i, M2) - v_ref`` (0 where the head
    stopped, ``c_i = -1``); the same quantity :class:`FeatureSource` accumulates.
    """
    sel = PredictiveActionSelector(m.self_motion)
    effects = np.array([sel.visual_effect(c) for c in range(sel.n_contexts)])
    steps = np.array([effects[int(c)] if c >= 0 else np.zeros(2) for c in c_opt])
    return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])


__all__ = [
    "FEATURE_WINDOW",
    "JUMP_DEG",
    "OCCLUSION_MODES",
    "SIZES",
    "SM_STEP_DEG",
    "SWITCH_STEPS",
    "UNTAUGHT_JUMP_DEG",
    "P3Config",
    "P3Models",
    "SimulatedHead",
    "config_of",
    "jump_targets",
    "jump_trial",
    "longest_loss",
    "models",
    "occlusion_setup",
    "occlusion_trial",
    "pyplot",
    "run_episode",
    "scale_note",
    "seen_mask",
    "self_motion_offsets",
    "sizes",
    "stages",
    "switch_trial",
    "tracking_runs",
    "training_summary",
    "true_errors",
    "untaught_jump_runs",
]
