"""The training runs of P1's judgments: P1's combinations, and the runs reported beside them.

P1 averages over six training-run combinations: two trainings of the forward model times three
of the mixture model (§4.1). :func:`training_runs` builds them through the models pipeline
(:mod:`~anticipation.experiments.p1._pipeline`); the denoiser applies Algorithm 1 exactly.
Two further sets of runs show what the denoiser does to the judgments (issue 15); neither
changes P1's rows or their targets:

- :func:`forward_only_runs`: each forward model alone, no denoiser;
- :func:`gated_runs`: P1's combinations with the denoiser's novelty gate
  (:mod:`~anticipation.denoise.novelty`): tiles that no unit explains stay as predicted.

The experiments reach all of them as ``J.<name>`` (:mod:`~anticipation.experiments.p1.
_judgments` re-exports them), so that a test replaces one in one place.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from anticipation.experiments.base import RunContext

NOVELTY_QUANTILE: dict[str, float] = {"p1": 0.999, "transport": 0.95}
"""The novelty gate's quantile per forward model, chosen on the validation dead ends.

Paper scale, seed 0, the six combinations of each model, q = 5, the 16 dead ends and passages of
``world/validation.py`` judged by the avoidance (step cap 200) and by the recursive search
(depth 10); scratch scripts, ``docs/results/p1.md`` (2026-12-18). Rule: the quantile at which
the most combinations judge all 16 right with both plans; of tied ones the largest (the most
tiles left to Algorithm 1). Combinations all right with both plans:

- transport: 0.9 and 0.95: 6 of 6; 0.98 and 0.99: 0 of 6 (the search errs on set-ups 9 and
  10, the avoidance is right in all 6); without the gate the avoidance makes 2-4 errors in
  each combination and the search (one measured) 3.
- Eq. 1: 0.995: 2, 0.998: 2, 0.999: 5, 1.0: 3 of 6 (the search is right in all 6 at every
  quantile; the avoidance decides). Eq. 1's chains carry phantom blobs that only the denoiser
  removes; a lower quantile calls them novel and keeps them. Without the gate the avoidance
  is right in 2 of 6.
"""


@dataclass(frozen=True)
class TrainingRun:
    """One training-run combination: a forward model and a denoiser (model directories).

    ``prediction_noise`` is the forward model's measured s², given to the denoiser
    (:func:`~anticipation.experiments.p1._pipeline.prediction_noise`); ``novelty_quantile``
    turns the denoiser's novelty gate on (``None``: P1's Algorithm 1; :func:`gated_runs`).
    """

    label: str
    forward: str
    denoiser: str | None
    prediction_noise: float = 0.0
    novelty_quantile: float | None = None


def training_runs(
    ctx: RunContext, q: int = 5, denoiser_runs: int | None = None
) -> list[TrainingRun]:
    """The training-run combinations of this scale: forward runs x denoiser runs.

    The numbers per scale are ``_pipeline.RUNS`` (P1 §4.1: 2 x 3 = 6 at paper scale).

    Args:
        ctx: the run context.
        q: principal components of the denoiser (P1: 5).
        denoiser_runs: use only the first this many denoiser trainings (a budget cut for
            sweeps that train a denoiser per value); ``None``: all of the scale's.
    """
    from anticipation.experiments.p1 import _pipeline as pipe

    n_fwd, n_den = pipe.RUNS[ctx.scale]
    if denoiser_runs is not None:
        n_den = min(n_den, denoiser_runs)
    runs = []
    for i in range(n_fwd):
        fwd = pipe.p1_forward(ctx, run=i)
        s2 = pipe.prediction_noise(ctx, run=i)
        for j in range(n_den):
            den = pipe.p1_denoiser(ctx, run=j, q=q)
            runs.append(TrainingRun(f"F{i + 1}D{j + 1}", str(fwd), str(den), s2))
    return runs


def runs_caveat(runs: list[TrainingRun]) -> str:
    """The report's caveat for a judgment resting on fewer training runs than P1's 2 × 3.

    Example:
        >>> runs_caveat([TrainingRun("F1D1", "f", "d", 0.0)])
        'rests on one training run (P1: 6 combinations of 2 forward and 3 denoiser runs)'
    """
    forward = {r.forward for r in runs}
    p1 = "P1: 6 combinations of 2 forward and 3 denoiser runs"
    if len(runs) == 1:
        return f"rests on one training run ({p1})"
    if len(forward) == 1:
        return f"{len(runs)} runs sharing one forward-model training ({p1})"
    if len(runs) < 6:
        return f"rests on {len(runs)} training runs ({p1})"
    return ""


def forward_only_runs(ctx: RunContext) -> list[TrainingRun]:
    """One run per forward-model training, without denoiser: the forward model alone.

    Reported beside P1's combinations (``forward_alone`` in ``p1.fig13``, ``p1.fig16`` and
    ``p1.validation``): what the forward model's own chains judge, and so what the denoiser
    adds to them (or takes away).
    """
    from anticipation.experiments.p1 import _pipeline as pipe

    n_fwd, _ = pipe.RUNS[ctx.scale]
    return [TrainingRun(f"F{i + 1}", str(pipe.p1_forward(ctx, run=i)), None) for i in range(n_fwd)]


def novelty_quantile(ctx: Any) -> float:
    """:data:`NOVELTY_QUANTILE` of the run context's forward model.

    Raises:
        ConfigError: a forward model without a chosen quantile (a model of one's own: choose
            it on the validation scenes, ``p1.validation``, and add it).
    """
    from anticipation.errors import ConfigError
    from anticipation.experiments.p1._pipeline import forward_name

    name = forward_name(ctx)
    if name not in NOVELTY_QUANTILE:
        raise ConfigError(
            f"experiments/p1/_runs.py: NOVELTY_QUANTILE has no quantile for forward model "
            f"{name!r} (allowed: {sorted(NOVELTY_QUANTILE)}); choose one on the validation "
            "scenes (p1.validation) and add it"
        )
    return NOVELTY_QUANTILE[name]


def gated_runs(ctx: Any, runs: list[TrainingRun]) -> list[TrainingRun]:
    """``runs`` (P1's combinations) with the denoiser's novelty gate on, labels ``F1D1g``, ...

    The quantile is :func:`novelty_quantile` of the run context's forward model.
    """
    quantile = novelty_quantile(ctx)
    return [
        dataclasses.replace(r, label=f"{r.label}g", novelty_quantile=quantile)
        for r in runs
        if r.denoiser is not None
    ]
