"""Every P1 experiment once more for each forward model beyond Eq. 1 (issue 15).

P1's experiments (``p1.onestep``, ``p1.fig7``, ``p1.fig10``, ``p1.fig13``, ``p1.fig14``,
``p1.fig15``, ``p1.fig16``, ``p1.chains``, ``p1.validation``) get their forward model from the
pipeline (:func:`~anticipation.experiments.p1._pipeline.p1_forward`), which reads the run context's
``forward_model``. For each further model of :data:`VARIANT_MODELS` this module registers a twin
of each experiment, id ``<id>.<model>`` (``p1.fig13.transport``): the same protocol, scenes,
denoisers, targets and seeds, only the forward model differs, and its figures carry the model's
name as a prefix. The report lists a twin right after its original, so each figure's rows for
Eq. 1 and for the other model stand side by side.

``anticipation reproduce --forward p1`` leaves the twins out; ``--only p1.fig13.transport`` runs
one.
"""

from __future__ import annotations

import functools
from typing import Any

from anticipation.experiments.base import (
    Experiment,
    ExperimentResult,
    RunContext,
    StageTask,
    register,
)
from anticipation.experiments.p1 import (
    chains,
    fig7,
    fig10,
    fig13,
    fig14,
    fig15,
    fig16,
    onestep,
    validation,
)

VARIANT_MODELS = {"transport": "transport model"}
"""Forward model short name -> how the report names it (Eq. 1, ``p1``, is the original)."""

WRAPPED = (
    onestep,
    fig7,
    fig10,
    fig13,
    fig14,
    fig15,
    fig16,
    chains,
    validation,
)
"""The experiment modules that simulate with P1's forward model."""


def variant_id(base_id: str, model: str) -> str:
    """The id of ``base_id``'s twin for forward model ``model`` (``p1.fig13.transport``)."""
    return f"{base_id}.{model}"


def forward_of(experiment_id: str) -> str:
    """The forward model an experiment id simulates with (``p1`` for the originals)."""
    last = experiment_id.rsplit(".", 1)[-1]
    return last if last in VARIANT_MODELS else "p1"


def run_with_forward_model(
    base_run: Any, model: str, experiment_id: str, ctx: RunContext
) -> ExperimentResult:
    """Run ``base_run`` with ``ctx.forward_model = model`` and relabel its result."""
    ctx.forward_model = model
    try:
        result = base_run(ctx)
    finally:
        ctx.forward_model = "p1"
    result.id = experiment_id
    result.title = f"{result.title} [{VARIANT_MODELS[model]}]"
    return result


def stages_with_forward_model(base_stages: Any, model: str, ctx: RunContext) -> list[StageTask]:
    """The stages ``base_stages`` declares with ``ctx.forward_model = model`` (none if ``None``)."""
    if base_stages is None:
        return []
    ctx.forward_model = model
    try:
        return list(base_stages(ctx))
    finally:
        ctx.forward_model = "p1"


def register_twins(
    modules: tuple[Any, ...], run_twin: Any = run_with_forward_model
) -> list[Experiment]:
    """Register a twin ``<id>.<model>`` of each module's ``EXPERIMENT`` per further model.

    Args:
        modules: experiment modules, each with an ``EXPERIMENT`` that simulates through P1's
            pipeline (so that ``ctx.forward_model`` selects its forward model).
        run_twin: ``(base_run, model, twin_id, ctx) -> ExperimentResult``; a wrapper defined in
            the registering module makes the twin's code fingerprint start there (the act
            layer's twins use this).
    """
    out = []
    for module in modules:
        base = module.EXPERIMENT
        for model, label in VARIANT_MODELS.items():
            vid = variant_id(base.id, model)
            out.append(
                register(
                    Experiment(
                        id=vid,
                        paper=base.paper,
                        title=f"{base.title} [{label}]",
                        run=functools.partial(run_twin, base.run, model, vid),
                        stages=functools.partial(stages_with_forward_model, base.stages, model),
                    )
                )
            )
    return out


EXPERIMENTS = register_twins(WRAPPED)
