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
swept, which only paper scale affords (the tree doubles with each depth). That the batched
search equals the depth-first one is a property of the code, tested in
``tests/simulate/test_search.py``; here it is only reported (``depth_first_vs_level``).
"""

from __future__ import annotations

import numpy as np

from anticipation.experiments.base import (
    Experiment,
    ExperimentResult,
    Figure,
    RunContext,
    Target,
    register,
)
from anticipation.experiments.p1 import _judgments as J
from anticipation.experiments.p1.fig13 import score
from anticipation.simulate.search import RecursiveSearch

ID = "p1.fig16"
DEPTHS_PER_SCALE = {
    "tiny": [1, 2, 3],
    "quick": [2, 4, 6, 9],
    "paper": [2, 4, 6, 8, 9, 10, 11, 12, 13, 14],
}
"""Maximum depths swept per scale (P1 Fig. 16's grid is not given; 9-12 is its good range)."""
RUNS_PER_SCALE = {"tiny": 1, "quick": 1, "paper": None}
"""Training runs searched (the first ones; ``None``: all, P1's six at paper scale). The search
is the costly judgment: with a model whose mental images rarely meet a stop condition the tree
is nearly full (16 x 1 022 branches x 2 steps at depth 9, about 2.5 min on 2 busy cores at
the ~5 ms per batched image-step measured here), so quick scale searches one run."""
FIG17_DEPTH = 10
FIG17_SETUP = 16
COMPARE = {"tiny": (2, 2), "quick": (4, 4), "paper": (10, 16)}
"""(maximum depth, number of setups) at which the literal depth-first search, one image per
forward call, is timed against the batched level-order one (it is the slow one)."""
PAPER_STEPS = {"mean": 8001, "min": 6236, "max": 10446}
GOOD_DEPTHS = (9, 12)


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring)."""
    scenes = J.observe_group(ctx, "p1-deadend")
    runs = J.training_runs(ctx)[: RUNS_PER_SCALE[ctx.scale]]
    depths = DEPTHS_PER_SCALE[ctx.scale]
    shown_depth = FIG17_DEPTH if FIG17_DEPTH in depths else depths[-1]
    search = RecursiveSearch(max_depth=shown_depth)
    n = len(runs)
    replay = min(FIG17_SETUP, len(scenes.names)) - 1
    outs = ctx.map(
        J.run_search_task,
        runs,
        [search] * n,
        [scenes.images] * n,
        [scenes.center] * n,
        [depths] * n,
        [replay] + [None] * (n - 1),
        desc=f"{ID} search sweep",
    )
    errors = np.zeros((n, len(depths)))
    steps = np.zeros((n, len(depths)), dtype=np.int64)
    computed = np.zeros(n, dtype=np.int64)
    for r, o in enumerate(outs):
        for k, d in enumerate(depths):
            res = o["depths"][d]
            e = score(res["verdicts"], scenes.labels)
            errors[r, k] = len(e["dead_end"]) + len(e["passage"])
            steps[r, k] = int(np.sum(res["steps"]))
        computed[r] = int(np.sum(o["depths"][depths[-1]]["computed_steps"]))
    compare, n_compare = COMPARE[ctx.scale]
    timing = J.run_depth_first_task(
        runs[0], RecursiveSearch(max_depth=compare), scenes.images[:n_compare], scenes.center
    )
    same = timing["depth_first"]["verdicts"] == timing["level"]["verdicts"] and np.array_equal(
        timing["depth_first"]["steps"], timing["level"]["steps"]
    )

    err_stats = J.min_mean_max(errors)
    step_stats = J.min_mean_max(steps)
    k10 = depths.index(shown_depth)
    targets = depth_targets(depths, err_stats["mean"])
    for target in targets:
        target.caveat = J.runs_caveat(runs)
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
        "depth_first_vs_level": {
            "depth": compare,
            "setups": min(n_compare, len(scenes.names)),
            "steps_depth_first": int(np.sum(timing["depth_first"]["steps"])),
            "steps_level": int(np.sum(timing["level"]["steps"])),
            "computed_level": int(np.sum(timing["level"]["computed_steps"])),
            "wall_s_depth_first": round(float(timing["depth_first"]["wall_s"]), 3),
            "wall_s_level": round(float(timing["level"]["wall_s"]), 3),
            "same_verdicts_and_counts": bool(same),
        },
    }
    figures = [_plot(ctx, depths, err_stats, step_stats)]
    if "replay" in outs[0]:
        figures += _fig17(ctx, scenes, outs[0], runs[0], replay, shown_depth)
    notes = (
        f"Depths {depths} and {n} training run(s) at scale {ctx.scale} (P1: six runs; its "
        "depth grid is not stated). Steps are depth-first counts (P1's), totals over the 16 "
        f"setups; the whole tree to depth {depths[-1]} was expanded once per run "
        f"({computed.tolist()} prediction steps computed) and every smaller depth read from it."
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


def depth_targets(depths: list[int], mean_errors: list[float]) -> list[Target]:
    """The two targets of the module docstring from the mean error at each swept depth."""
    lo, hi = GOOD_DEPTHS
    inside = {d: e for d, e in zip(depths, mean_errors, strict=True) if lo <= d <= hi}
    below = {d: e for d, e in zip(depths, mean_errors, strict=True) if d < lo}
    above = {d: e for d, e in zip(depths, mean_errors, strict=True) if d > hi}
    complete = sorted(inside) == list(range(lo, hi + 1))
    missing = sorted(set(range(lo, hi + 1)) - set(inside))
    note = {"depths not swept": missing} if missing else {}
    worst_in = max(inside.values(), default=float("nan"))
    outside = {**below, **above}
    higher = bool(below and above and all(e > worst_in for e in outside.values()))
    return [
        Target(
            f"mean classification error over the 16 setups < 1.0 at every maximum depth {lo}-{hi}",
            measured={"mean error per depth": inside, **note},
            meets=complete and all(e < 1.0 for e in inside.values()),
            paper="< 1.0 for depths 9-12",
            basis="paper",
        ),
        Target(
            f"outside depths {lo}-{hi} the mean error is higher: at every depth swept below "
            f"{lo} and above {hi} (at least one of each) it exceeds the highest at every depth "
            f"{lo}-{hi}",
            measured={
                f"highest at {lo}-{hi}": worst_in,
                "mean error per depth outside": outside,
                **note,
            },
            meets=complete and higher,
            paper="the error increased outside 9-12",
        ),
    ]


def _plot(ctx, depths, err_stats, step_stats) -> Figure:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(7.5, 2.8))
    m = np.array(err_stats["mean"])
    a.errorbar(
        depths,
        m,
        yerr=[m - np.array(err_stats["min"]), np.array(err_stats["max"]) - m],
        fmt="o-",
        ms=3,
        capsize=2,
    )
    a.axhline(1.0, ls=":", color="k", lw=0.8)
    a.set_xlabel("maximum search depth")
    a.set_ylabel("errors over 16 setups")
    s = np.array(step_stats["mean"])
    b.errorbar(
        depths,
        s,
        yerr=[s - np.array(step_stats["min"]), np.array(step_stats["max"]) - s],
        fmt="o-",
        ms=3,
        capsize=2,
    )
    b.set_yscale("log")
    b.set_xlabel("maximum search depth")
    b.set_ylabel("prediction steps, 16 setups")
    fig.tight_layout()
    rel = ctx.save_figure(fig, "p1_fig16_errors_vs_depth.png", dpi=110)
    return Figure(
        rel,
        "P1 Fig. 16: classification errors over the 16 setups versus the maximum search depth "
        "(left; mean over training runs, bars min/max; P1: < 1.0 for depths 9-12) and the "
        "depth-first prediction steps (right; P1: 8001 at depth 10).",
    )


def _fig17(ctx, scenes, out, tr, k, depth) -> list[Figure]:
    rep = out["replay"]
    frames = [
        J.annotate(im, scenes.center, s)
        for im, s in zip(rep["images"], rep["sectors"], strict=True)
    ]
    verdict = out["depths"][depth]["verdicts"][k]
    gif, rel_gif = ctx.figure_path("p1_fig17_search.gif")
    J.save_gif(gif, frames)
    png, rel_png = ctx.figure_path("p1_fig17_search.png")
    shown = J.pick_frames(len(frames), 30)
    J.save_strip(
        png,
        [[frames[j] for j in shown[i : i + 10]] for i in range(0, len(shown), 10)],
        [""] * ((len(shown) + 9) // 10),
        [[f"step {j}" for j in shown[i : i + 10]] for i in range(0, len(shown), 10)],
    )
    what = "the path that found the exit" if verdict == "passage" else "the deepest path tried"
    return [
        Figure(
            rel_gif,
            f"P1 Fig. 17: recursive search at maximum depth {depth}, setup {k + 1} (training run "
            f"{tr.label}): {what}; verdict {verdict.replace('_', ' ')}.",
        ),
        Figure(rel_png, f"P1 Fig. 17 frame by frame ({len(frames) - 1} prediction steps)."),
    ]


EXPERIMENT = register(
    Experiment(
        id=ID,
        paper="p1",
        title="P1 Figs. 16-17: dead end or passage by a simulated recursive search",
        run=run,
    )
)
