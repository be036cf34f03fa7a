"""P3: tracking a hidden object with an anticipating head (CTRNN forward model).

One public module per figure (``fig4`` … ``fig8``); the private modules hold their shared
stages: ``_models`` (sizes per scale, recordings and the two CTRNNs), ``_head`` (the simulated
head as the closed loop's robot, scored against its ground truth), ``_jumps`` (the Fig. 4
interaction) and ``_scenarios`` (the Fig. 7 occlusion and Fig. 8 switching set-ups);
``_pipeline`` gathers them in one namespace. The closed loop itself is the library's
(:mod:`anticipation.simulate.tracking`).

The names below are what the command line needs (``anticipation p3 track``, ``train``'s
recipes).
"""

from anticipation.experiments.p3._head import SimulatedHead, run_episode, true_errors
from anticipation.experiments.p3._jumps import jump_targets
from anticipation.experiments.p3._models import SIZES, SM_STEP_DEG, P3Config, sizes
from anticipation.experiments.p3._pipeline import pyplot
from anticipation.experiments.p3._scenarios import SWITCH_STEPS, occlusion_setup
from anticipation.simulate.tracking import P3Models

__all__ = [
    "SIZES",
    "SM_STEP_DEG",
    "SWITCH_STEPS",
    "P3Config",
    "P3Models",
    "SimulatedHead",
    "jump_targets",
    "occlusion_setup",
    "pyplot",
    "run_episode",
    "sizes",
    "true_errors",
]
