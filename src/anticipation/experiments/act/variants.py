"""act.pass once more for each forward model beyond Eq. 1 (issue 15's twins, issue 16).

``act.pass`` gets its forward model through P1's pipeline (``_judgments.training_runs`` calls
``_pipeline.p1_forward``, which reads the run context's ``forward_model``), like P1's own
experiments. As :mod:`anticipation.experiments.p1.variants` does for those, this module
registers a twin ``act.pass.<model>`` (``act.pass.transport``) for each model of
``p1.variants.VARIANT_MODELS``: the same set-ups, seeds, policies, targets and learned
classifier; only the forward model differs, and its figures carry the model's name as a prefix.
The report lists it right after ``act.pass``.

It lives here, not in ``p1.variants``, so that P1's experiments never import the act layer.
``anticipation reproduce --forward p1`` leaves the twin out, as it leaves out P1's twins (the
ids end in the model's name: ``p1.variants.forward_of``).
"""

from __future__ import annotations

from anticipation.experiments.act import passage
from anticipation.experiments.base import ExperimentResult, RunContext
from anticipation.experiments.p1.variants import register_twins, run_with_forward_model

WRAPPED = (passage,)
"""The act experiment modules that simulate with P1's forward model."""


def run_twin(base_run, model: str, experiment_id: str, ctx: RunContext) -> ExperimentResult:
    """``base_run`` with forward model ``model`` (``p1.variants.run_with_forward_model``).

    Defined here so that the twin's code fingerprint starts from this module and so covers
    ``act.passage`` (a result cache key that followed only ``p1.variants`` would miss it).
    """
    return run_with_forward_model(base_run, model, experiment_id, ctx)


EXPERIMENTS = register_twins(WRAPPED, run_twin)
