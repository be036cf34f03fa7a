"""Acting on the papers' judgments in a closed loop (issue 16): passing, goals.

``passage`` (``act.pass``) and ``goal`` (``act.goal``) are experiments; ``_drives`` holds
``act.pass``'s drives and its learned classifier, ``_tactile`` the tactile exploration it
learns from (a cached stage), ``_outputs`` draws the closed-loop figures.

The names below are what the command line needs (``anticipation drive``).
"""

from anticipation.experiments.act._drives import (
    LEARNED_BRANCH_HOLD,
    LEARNED_FORWARD_BIAS,
    LEARNED_HORIZON,
    LEARNED_THRESHOLD,
    RULES_HORIZON,
    fit_classifier,
    plan_horizon,
)
from anticipation.experiments.act._outputs import side_by_side, trajectory_figure

__all__ = [
    "LEARNED_BRANCH_HOLD",
    "LEARNED_FORWARD_BIAS",
    "LEARNED_HORIZON",
    "LEARNED_THRESHOLD",
    "RULES_HORIZON",
    "fit_classifier",
    "plan_horizon",
    "side_by_side",
    "trajectory_figure",
]
