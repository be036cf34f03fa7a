"""P1 Figs. 16-17: dead end or passage by a simulated recursive search (P1 §4.3).

Each training run searches the 16 setups for an exit (:class:`~anticipation.simulate.search.
RecursiveSearch`: moves (20, 50) and (50, 20) mm/s, two prediction steps per branch, the first
direction alternating with depth, the stop conditions of §4.2). One exhaustive expansion to the
largest depth gives the result of every smaller maximum depth exactly. Measured: classification
errors over the 16 setups versus the maximum depth (P1: mean < 1.0 for depths 9-12, rising
outside), the depth-first prediction steps for all 16 setups at depth 10 (P1: 8001 on average,
min 6236, max 10446; per training run in ``steps_total_depth10_per_run``, from which the report
computes P1 §5's "about 30 times" the obstacle avoidance's steps), the wall time of the batched
level-order search against the literal depth-first one, and the movement found for setup 16
(Fig. 17).

Targets (issue 14): (1) the mean error over the 16 setups is < 1 at every maximum depth 9, 10,
11 and 12; (2) outside that range it is higher: at every depth swept below 9 and above 12 (at
least one of each) the mean error exceeds the highest one at depths 9-12. Both need depths 9-12
swept and depths on either side: quick scale sweeps paper scale's depth grid with one training
run (its cost: ``docs/results/p1.md``). That the batched
search equals the depth-first one is a property of the code, tested in
``tests/simulate/test_search.py``; here it is only reported (``depth_first_vs_level``).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from anticipation.experiments.base import (
    Experiment,
    ExperimentResult,
    Figure,
    RunContext,
    register,
)
from anticipation.experiments.p1 import _judgments as J
from anticipation.experiments.p1 import _stages as S
from anticipation.experiments.p1._config import P1Config
from anticipation.experiments.p1._deadends import (  # noqa: F401  (p1_fig16.depth_targets)
    GOOD_DEPTHS,
    depth_targets,
    order_comparison,
    search_errors,
)
from anticipation.simulate.search import RecursiveSearch

ID = "p1.fig16"
PAPER_STEPS = {"mean": 8001, "min": 6236, "max": 10446}


@dataclasses.dataclass(frozen=True)
class Fig16Config(P1Config):
    """Sizes and protocol of P1 Figs. 16-17.

    Attributes:
        depths: maximum depths swept (P1 Fig. 16's grid is not given; 9-12 is its good range).
        runs: training runs searched (the first ones; ``None``: all, P1's six at paper
            scale). The search is the costly judgment (a nearly full tree is 16 x 1 022
            branches x 2 steps at depth 9), so quick scale searches one run.
        fig17_depth: the depth shown as Fig. 17 (the deepest swept if absent).
        fig17_setup: the setup (1-based) of Fig. 17.
        compare_depth, compare_setups: maximum depth and number of setups at which the literal
            depth-first search (one image per forward call, the slow one) is timed against
            the batched level-order one.
        good_depths: P1's good depth range (first, last).
    """

    depths: tuple[int, ...] = (2, 4, 6, 8, 9, 10, 11, 12, 13, 14)
    runs: int | None = 1
    fig17_depth: int = 10
    fig17_setup: int = 16
    compare_depth: int = 4
    compare_setups: int = 4
    good_depths: tuple[int, int] = GOOD_DEPTHS

    PER_SCALE = {
        "tiny": {"depths": (1, 2, 3), "compare_depth": 2, "compare_setups": 2},
        "quick": {},
        "paper": {
            "runs": None,
            "compare_depth": 10,
            "compare_setups": 16,
        },
    }


def _sweep(
    ctx: RunContext,
    runs: list[J.TrainingRun],
    search: RecursiveSearch,
    scenes: J.SceneImages,
    depths: list[int],
    replay: int | None,
    desc: str,
) -> list[dict[str, Any]]:
    """``J.run_search_task`` for every run (the first one replays set-up ``replay``)."""
    n = len(runs)
    args = ([search] * n, [scenes.images] * n, [scenes.center] * n, [depths] * n)
    return ctx.map(J.run_search_task, runs, *args, [replay] + [None] * (n - 1), desc=desc)


def measure(ctx: RunContext, cfg: Fig16Config) -> dict[str, Any]:
    """Search the 16 setups for every training run and depth; time depth-first against level.

    Returns:
        ``scenes``, ``runs``, ``depths``, ``shown_depth`` and ``replay`` (Fig. 17's depth and
        setup index), ``outs`` (``J.run_search_task`` per run), ``errors``, ``steps``,
        ``computed`` (``_deadends.search_errors``), ``timing`` (``J.run_depth_first_task``);
        ``forward_alone`` and ``novelty_gate``: the errors per depth of each forward model
        searching alone, and of P1's runs with the denoiser's novelty gate.
    """
    scenes = J.observe_group(ctx, "p1-deadend")
    runs = J.training_runs(ctx)[: cfg.runs]
    depths = list(cfg.depths)
    shown_depth = cfg.fig17_depth if cfg.fig17_depth in depths else depths[-1]
    search = RecursiveSearch(max_depth=shown_depth)
    replay = min(cfg.fig17_setup, len(scenes.names)) - 1
    outs = _sweep(ctx, runs, search, scenes, depths, replay, f"{ID} search sweep")
    errors, steps, computed = search_errors(outs, depths, scenes.labels)
    side = {}  # beside P1's runs: each forward model alone; the novelty-gated denoiser
    gated = J.gated_runs(ctx, runs)  # runs: already cut to cfg.runs
    for key, extra in (("forward_alone", J.forward_only_runs(ctx)), ("novelty_gate", gated)):
        more = extra[: cfg.runs]
        e_errors, _, e_computed = search_errors(
            _sweep(ctx, more, search, scenes, depths, None, f"{ID} {key}"), depths, scenes.labels
        )
        side[key] = {
            "runs": [r.label for r in more],
            "errors": J.min_mean_max(e_errors),
            "computed_steps_sweep": e_computed.tolist(),
        }
    timing = J.run_depth_first_task(
        runs[0],
        RecursiveSearch(max_depth=cfg.compare_depth),
        scenes.images[: cfg.compare_setups],
        scenes.center,
    )
    return {
        "scenes": scenes,
        "runs": runs,
        "depths": depths,
        "shown_depth": shown_depth,
        "replay": replay,
        "outs": outs,
        "errors": errors,
        "steps": steps,
        "computed": computed,
        "timing": timing,
        **side,
    }


def figures(ctx: RunContext, cfg: Fig16Config, measured: dict[str, Any]) -> list[Figure]:
    """Fig. 16 (errors and steps versus depth) and, when replayed, Fig. 17's search path."""
    from anticipation.experiments.p1._deadend_figures import depth_figure, search_figures

    err_stats, step_stats = J.min_mean_max(measured["errors"]), J.min_mean_max(measured["steps"])
    out = [depth_figure(ctx, measured["depths"], err_stats, step_stats)]
    first, k, depth = measured["outs"][0], measured["replay"], measured["shown_depth"]
    if "replay" in first:
        out += search_figures(ctx, measured["scenes"], first, measured["runs"][0], k, depth)
    return out


def result(cfg: Fig16Config, measured: dict[str, Any], figures: list[Figure]) -> ExperimentResult:
    """The two targets of the module docstring and the result."""
    scenes, runs, depths, outs = (measured[k] for k in ("scenes", "runs", "depths", "outs"))
    steps, computed, timing = measured["steps"], measured["computed"], measured["timing"]
    shown_depth, n = measured["shown_depth"], len(runs)
    err_stats = J.min_mean_max(measured["errors"])
    step_stats = J.min_mean_max(steps)
    k10 = depths.index(shown_depth)
    targets = depth_targets(depths, err_stats["mean"], cfg.good_depths)
    for target in targets:
        target.caveat = J.runs_caveat(runs)
    gate = measured["novelty_gate"]
    for target in depth_targets(depths, gate["errors"]["mean"], cfg.good_depths):
        target.description = f"with the novelty-gated denoiser (beyond P1): {target.description}"
        target.caveat = "beyond P1: the denoiser's novelty gate (denoise.novelty)"
        targets.append(target)
    values = {
        "runs": [tr.label for tr in runs],
        "depths": depths,
        "errors": err_stats,
        "steps_total": step_stats,
        f"steps_total_depth{shown_depth}": {
            "mean": float(steps[:, k10].mean()),
            "min": int(steps[:, k10].min()),
            "max": int(steps[:, k10].max()),
        },
        f"steps_total_depth{shown_depth}_per_run": steps[:, k10].tolist(),
        "computed_steps_sweep": computed.tolist(),
        "wall_s_sweep_per_run": [round(float(o["wall_s"]), 3) for o in outs],
        "depth_first_vs_level": order_comparison(
            timing, cfg.compare_depth, min(cfg.compare_setups, len(scenes.names))
        ),
        "forward_alone": measured["forward_alone"],
        "novelty_gate": gate,
    }
    notes = (
        f"Depths {depths} and {n} training run(s) at scale {cfg.scale} (P1: six runs; its "
        "depth grid is not stated). Steps are depth-first counts (P1's), totals over the 16 "
        f"setups; the whole tree to depth {depths[-1]} was expanded once per run "
        f"({computed.tolist()} prediction steps computed) and every smaller depth read from it. "
        "Beside the targets, forward_alone: each forward model searching without denoiser, "
        f"mean errors per depth {measured['forward_alone']['errors']['mean']}; novelty_gate: "
        f"the same runs with the denoiser's novelty gate, {gate['errors']['mean']}."
    )
    return ExperimentResult(
        id=ID,
        title="P1 Figs. 16-17: dead end or passage by a simulated recursive search",
        values=values,
        paper={"errors": "< 1.0 for depths 9-12", "steps_total_depth10": PAPER_STEPS},
        targets=targets,
        figures=figures,
        tables={
            "errors and steps per depth": [
                {
                    "max depth": d,
                    "errors (mean)": err_stats["mean"][k],
                    "errors (min-max)": f"{err_stats['min'][k]:g}-{err_stats['max'][k]:g}",
                    "steps, 16 setups (mean)": step_stats["mean"][k],
                }
                for k, d in enumerate(depths)
            ]
        },
        notes=notes,
    )


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring)."""
    cfg = Fig16Config.for_scale(ctx.scale)
    measured = measure(ctx, cfg)
    return result(cfg, measured, figures(ctx, cfg, measured))


EXPERIMENT = register(
    Experiment(
        id=ID,
        paper="p1",
        title="P1 Figs. 16-17: dead end or passage by a simulated recursive search",
        run=run,
        stages=S.training_stages,
    )
)
