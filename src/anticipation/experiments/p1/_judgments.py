"""Training runs of P1's judgment experiments (Figs. 9-17) and the executor tasks that judge.

P1 averages over six training-run combinations: two trainings of the forward model times three
of the mixture model (§4.1). :func:`training_runs` builds them through the models pipeline
(:mod:`~anticipation.experiments.p1._pipeline`); :func:`run_plan_task` and
:func:`run_search_task` are the module-level tasks that ``ctx.map`` sends to the executor, one
per training run, each loading its two model directories (:func:`load_run`) and running one plan
on every scene at once (the scenes share the anticipator's batches).

The observed test scenes (:mod:`~anticipation.experiments.p1._scenes`) and the drawings
(:mod:`~anticipation.experiments.p1._drawings`) are imported here too, so that the experiments
reach every shared judgment stage as ``J.<name>`` (and a test can replace one in one place).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from anticipation.experiments.base import RunContext
from anticipation.experiments.p1._drawings import (  # noqa: F401  (J.annotate, J.save_gif, ...)
    SECTOR_BEARINGS_DEG,
    annotate,
    gif_bytes,
    pick_frames,
    save_gif,
    save_strip,
)
from anticipation.experiments.p1._scenes import (  # noqa: F401  (J.observe_group, ...)
    SceneImages,
    _natural_key,
    observe_group,
)


@dataclass(frozen=True)
class TrainingRun:
    """One training-run combination: a forward model and a denoiser (model directories).

    ``prediction_noise`` is the forward model's measured s², given to the denoiser
    (:func:`~anticipation.experiments.p1._pipeline.prediction_noise`).
    """

    label: str
    forward: str
    denoiser: str | None
    prediction_noise: float = 0.0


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


def forward_only_runs(ctx: RunContext) -> list[TrainingRun]:
    """One run per forward-model training, without denoiser: the forward model alone.

    Reported beside P1's combinations (``forward_alone`` in ``p1.fig13`` and
    ``p1.validation``): what the forward model's own chains judge, and so what the denoiser
    adds to them (or takes away).
    """
    from anticipation.experiments.p1 import _pipeline as pipe

    n_fwd, _ = pipe.RUNS[ctx.scale]
    return [TrainingRun(f"F{i + 1}", str(pipe.p1_forward(ctx, run=i)), None) for i in range(n_fwd)]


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


def load_run(run: TrainingRun) -> Any:
    """The anticipator (forward model then denoiser) of one training run."""
    from anticipation.simulate import load_anticipator

    return load_anticipator(
        run.forward, run.denoiser, run.prediction_noise if run.denoiser else None
    )


def run_plan_task(
    run: TrainingRun, plan: Any, images: np.ndarray, center: tuple[float, float], keep: bool
) -> dict[str, Any]:
    """One training run's simulations of ``plan`` on every scene (an executor task).

    Returns:
        ``{"verdicts", "steps", "sectors", "commands", "images"}`` per scene, plain arrays.
    """
    import time

    from anticipation.simulate.plans import retina_sectors

    anticipator = load_run(run)
    start = time.perf_counter()
    res = plan.run(anticipator, images, retina_sectors(center=center), keep=keep)
    return {
        "verdicts": res.verdicts,
        "steps": res.steps,
        "sectors": res.sectors,
        "commands": res.commands,
        "images": res.images,
        "wall_s": time.perf_counter() - start,
    }


def map_plan(
    ctx: Any, plan: Any, runs: list[TrainingRun], scenes: Any, keep: bool, desc: str
) -> list[dict[str, Any]]:
    """Simulate ``plan`` on every scene of ``scenes`` for each training run, on ``ctx``'s executor.

    Returns:
        One :func:`run_plan_task` result per run, in the order of ``runs``.
    """
    n = len(runs)
    return ctx.map(
        run_plan_task,
        list(runs),
        [plan] * n,
        [scenes.images] * n,
        [scenes.center] * n,
        [keep] * n,
        desc=desc,
    )


def run_search_task(
    run: TrainingRun,
    search: Any,
    images: np.ndarray,
    center: tuple[float, float],
    depths: list[int],
    replay: int | None,
) -> dict[str, Any]:
    """One training run's recursive-search sweep over ``depths`` (an executor task).

    Args:
        run: the training run.
        search: a ``RecursiveSearch`` (its ``max_depth`` is ignored; ``depths`` are swept).
        images: ``(S, 40, 40)`` start images.
        center: the retina's robot centre.
        depths: maximum depths to evaluate (from one exhaustive expansion).
        replay: index of a scene whose path at ``search.max_depth`` is replayed for a figure.
    """
    from anticipation.simulate.plans import retina_sectors

    anticipator = load_run(run)
    sectors = retina_sectors(center=center)
    sweep = search.sweep(anticipator, images, sectors, depths)
    out: dict[str, Any] = {
        "depths": {
            d: {
                "verdicts": r.verdicts,
                "steps": r.steps,
                "computed_steps": r.computed_steps,
                "paths": r.paths,
            }
            for d, r in sweep.items()
        },
        "wall_s": next(iter(sweep.values())).wall_s,
    }
    if replay is not None and search.max_depth in sweep:
        r = sweep[search.max_depth]
        if r.commands[replay] is not None:
            cmds = r.commands[replay]
        else:
            path, last = r.deepest[replay]
            cmds = search.path_commands(path, last)
        seq = search.replay(anticipator, images[replay], cmds)
        out["replay"] = {"images": seq, "sectors": sectors(seq), "commands": cmds}
    return out


def run_depth_first_task(
    run: TrainingRun, search: Any, images: np.ndarray, center: tuple[float, float]
) -> dict[str, Any]:
    """The literal depth-first search and the level-order one on the same scenes (timing)."""
    from dataclasses import replace

    from anticipation.simulate.plans import retina_sectors

    anticipator = load_run(run)
    sectors = retina_sectors(center=center)
    out = {}
    for order in ("depth_first", "level"):
        r = replace(search, order=order).run(anticipator, images, sectors)
        out[order] = {
            "verdicts": r.verdicts,
            "steps": r.steps,
            "computed_steps": r.computed_steps,
            "wall_s": r.wall_s,
        }
    return out


def min_mean_max(values: np.ndarray, axis: int = 0) -> dict[str, list[float]]:
    """``{"mean", "min", "max"}`` of ``values`` along ``axis`` (over training runs)."""
    v = np.asarray(values, dtype=np.float64)
    return {
        "mean": v.mean(axis=axis).tolist(),
        "min": v.min(axis=axis).tolist(),
        "max": v.max(axis=axis).tolist(),
    }
