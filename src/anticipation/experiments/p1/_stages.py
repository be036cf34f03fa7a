"""The training stages P1's experiments declare, so that the driver builds them ahead in parallel.

Each P1 experiment registers ``stages=`` one of these (:mod:`~anticipation.experiments.
stage_tasks`): the exploration dataset, the forward-model trainings and the denoiser trainings
(with their Neural Gas initialisations) that its ``measure`` will ask the pipeline for
(:mod:`~anticipation.experiments.p1._pipeline`). The forward model is the run context's
(``ctx.forward_model``: a twin for the transport model declares the transport trainings).
``tests/e2e/test_reproduce_tiny.py`` checks every declaration against the stages the
experiment asks for at tiny scale.
"""

from __future__ import annotations

from collections.abc import Iterable

from anticipation.experiments.base import RunContext, StageTask
from anticipation.experiments.p1 import _pipeline as pipe


def dataset_stage() -> StageTask:
    """The exploration dataset (every other P1 stage reads it)."""
    return StageTask(pipe.p1_dataset)


def forward_stage(run: int, model: str) -> StageTask:
    """Forward-model training run ``run`` of ``model`` (``"p1"`` or ``"transport"``)."""
    return StageTask(pipe.p1_forward, (run, model), after=(dataset_stage(),))


def denoiser_stage(run: int, q: int) -> StageTask:
    """Denoiser training run ``run`` with ``q`` components, after its Neural Gas."""
    neural_gas = StageTask(pipe._neural_gas, (run,), after=(dataset_stage(),))
    return StageTask(pipe.p1_denoiser, (run, q), after=(neural_gas,))


def training_stages(
    ctx: RunContext,
    qs: Iterable[int] = (5,),
    forward_runs: int | None = None,
    denoiser_runs: int | None = None,
) -> list[StageTask]:
    """The first ``forward_runs`` forward trainings and ``denoiser_runs`` denoisers per q.

    ``None`` means all of the scale's (``_pipeline.RUNS``), as ``_runs.training_runs`` uses.
    """
    n_fwd, n_den = pipe.RUNS[ctx.scale]
    n_fwd = n_fwd if forward_runs is None else min(n_fwd, forward_runs)
    n_den = n_den if denoiser_runs is None else min(n_den, denoiser_runs)
    model = pipe.forward_name(ctx)
    out = [forward_stage(i, model) for i in range(n_fwd)]
    return out + [denoiser_stage(j, int(q)) for q in qs for j in range(n_den)]


def config_stages(
    config: type,
    ctx: RunContext,
    *,
    forward_runs: int | None = None,
    denoiser_runs: int | None = None,
    denoiser_runs_field: str = "denoiser_runs",
) -> list[StageTask]:
    """:func:`training_stages` of the q values and runs an experiment's config names.

    Args:
        config: the experiment's config class (``for_scale(ctx.scale)`` gives its sizes); its
            ``qs`` (or ``q``, else 5) are the denoisers' q values.
        ctx: the run context.
        forward_runs: the forward trainings used (``None``: all).
        denoiser_runs: the denoiser trainings used per q (``None``: the config's field
            ``denoiser_runs_field`` if it has one, else all).
        denoiser_runs_field: the config field that cuts the denoiser runs (``fig16``'s
            ``runs`` cuts the combinations, whose first ones share forward run 0).
    """
    cfg = config.for_scale(ctx.scale)
    qs = getattr(cfg, "qs", None) or (getattr(cfg, "q", 5),)
    if denoiser_runs is None:
        denoiser_runs = getattr(cfg, denoiser_runs_field, None)
    return training_stages(ctx, qs, forward_runs, denoiser_runs)
