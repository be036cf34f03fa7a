"""The executor tasks that judge P1's scenes (Figs. 9-17), and the stages they share.

The training runs (P1's 2 × 3 combinations and the runs reported beside them) are built in
:mod:`~anticipation.experiments.p1._runs`; :func:`run_plan_task` and :func:`run_search_task`
are the module-level tasks that ``ctx.map`` sends to the executor, one per training run, each
loading its two model directories (:func:`load_run`) and running one plan on every scene at
once (the scenes share the anticipator's batches); :func:`side_judgments` judges with the side
runs.

The runs, the observed test scenes (:mod:`~anticipation.experiments.p1._scenes`) and the drawings
(:mod:`~anticipation.experiments.p1._drawings`) are imported here too, so that the experiments
reach every shared judgment stage as ``J.<name>`` (and a test can replace one in one place).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from anticipation.experiments.p1._drawings import (  # noqa: F401  (J.annotate, J.save_gif, ...)
    SECTOR_BEARINGS_DEG,
    annotate,
    gif_bytes,
    pick_frames,
    save_gif,
    save_strip,
)
from anticipation.experiments.p1._runs import (  # noqa: F401  (J.training_runs, ...)
    NOVELTY_QUANTILE,
    TrainingRun,
    forward_only_runs,
    gated_runs,
    novelty_quantile,
    runs_caveat,
    training_runs,
)
from anticipation.experiments.p1._scenes import (  # noqa: F401  (J.observe_group, ...)
    SceneImages,
    _natural_key,
    observe_group,
)


def load_run(run: TrainingRun) -> Any:
    """The anticipator (forward model then denoiser) of one training run."""
    from anticipation.simulate import load_anticipator

    return load_anticipator(
        run.forward,
        run.denoiser,
        run.prediction_noise if run.denoiser else None,
        novelty_quantile=run.novelty_quantile,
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


def side_judgments(
    ctx: Any, plan: Any, scenes: Any, desc: str, runs: list[TrainingRun]
) -> dict[str, dict[str, Any]]:
    """``plan`` judged beside P1's ``runs``: ``{"forward_alone": ..., "novelty_gate": ...}``.

    ``runs`` are the caller's :func:`training_runs` (gated here, not built again). Each value
    is :func:`~anticipation.experiments.p1._deadends.verdict_summary` of the runs of
    :func:`forward_only_runs` and of :func:`gated_runs`; ``novelty_gate`` also names its
    ``novelty_quantile``.
    """
    from anticipation.experiments.p1._deadends import verdict_summary

    out: dict[str, dict[str, Any]] = {}
    sides = (("forward_alone", forward_only_runs(ctx)), ("novelty_gate", gated_runs(ctx, runs)))
    for key, side in sides:
        outs = map_plan(ctx, plan, side, scenes, False, f"{desc} {key.replace('_', ' ')}")
        out[key] = verdict_summary(side, outs, scenes.labels)
    out["novelty_gate"]["novelty_quantile"] = novelty_quantile(ctx)
    return out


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
