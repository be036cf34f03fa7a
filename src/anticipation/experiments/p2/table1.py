"""P2 Table 1: goal-directed movements planned on the chain and executed in the world (P2 §3.2).

Protocol (P2 §3.2, issue 5): two sequences of runs per optimiser; each sequence starts with the
robot in the middle of the circle, and the robot is not moved between runs. A run: take an
image; draw a goal sector uniformly among the 10 and a goal value uniformly in [50, 65] px; plan
with :func:`~anticipation.simulate.goal.plan_goal` (chain grown from one link until the predicted
value is within 0.5 px, all speeds starting at zero); execute the planned commands in the
simulated world (:class:`~anticipation.world.pioneer.PioneerWorld` with P2's camera,
:func:`~anticipation.world.omnicam.p2_camera`; 2 s per link, with its speed noise); take the
final image and compare its goal-sector value with the goal. The goals of sequence ``j`` are the
same for every optimiser (the robot's path, and so its start images, differ).

Rows. Two are defined in P2's text (§3.2): *closer to goal* — "the final sector value was closer
to the desired than to the initial value", |final − goal| < |final − initial| (it moved more than
half-way to the goal, or past it); *right direction* — "the final sector value was changed in the
right direction (increasing or decreasing)". The others are ours: *found solution* — the planner
reached 0.5 px in prediction; *exact hit* — final value within 0.5 px of the goal (the
resolution limit P2 uses); *within one pixel* — within 1 px; *mean squared
error/link* — ``(final − goal)²`` in the goal sector divided by the run's number of links,
averaged over runs; *mean number of links* — over runs with a solution; *collisions* — runs in
which the robot touched a brick (reported besides: *contact episodes*, the colliding runs whose
previous run did not collide, since a robot pinned against a brick collides again in the next
runs). Reported besides, not a row: *closer than at the start*, |final − goal| < |initial − goal|
(an earlier reading of the row's label, kept for comparison).

The optimiser comparison (CEM against the better of SA and Powell) is a comparison of three
methods that all reach the goal in prediction, so what separates them in the world is model and
execution error, and the binomial spread of 100 runs is several points per row. It is therefore
judged on the runs of ``comparison_seeds`` goal seeds pooled (the protocol above repeated with
new goals, world noise and annealing draws; the first seed's runs are the table), each pooled
row reported with its standard error (:func:`standard_errors`). Two rows pull in opposite
directions: a longer chain lowers *mean squared error/link* at the same final error and raises
*mean number of links*; the final squared error itself is reported beside the rows (not a paper
row). CEM plans against the wheel-speed noise the robot measured in its p2-train data
(:func:`measured_speed_noise`; SA and Powell minimise the nominal cost, as in P2).

Measured rows per seed and the session notes behind these choices: ``docs/results/p2.md``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from anticipation.experiments.base import (
    Experiment,
    ExperimentResult,
    Figure,
    RunContext,
    register,
)
from anticipation.experiments.p2 import _pipeline as P
from anticipation.experiments.p2._goal_runs import (
    METHODS,
    goal_sequence,
    measured_speed_noise,
)
from anticipation.experiments.p2._table1_outputs import (
    table1_figure,
    tables,
)
from anticipation.experiments.p2._table1_rows import (
    NEAR_GOAL_PX,
    PAPER,
    ROWS,
    near_goal_failures,
    standard_errors,
    summarise,
)
from anticipation.experiments.p2._table1_targets import targets_of

ID = "p2.table1"


@dataclasses.dataclass(frozen=True)
class Table1Config(P.P2Config):
    """Table 1's config: P2's shared sizes.

    ``goal_sequences`` × ``goal_runs`` runs per method, chains up to ``goal_max_links`` links,
    Carter's ``anneal_max_iter``, the runs of ``comparison_seeds`` goal seeds pooled.
    """


def measure(ctx: RunContext, cfg: Table1Config) -> dict[str, Any]:
    """Every goal sequence of every method and goal seed, and the rows of their runs."""
    model_dir = P.model_dir(ctx, cfg)
    scene = P.circle_scene()
    cx, cy = P.circle_center(scene)
    speed_noise = measured_speed_noise(P.load(ctx, "p2-train"))
    n_seeds = int(cfg.comparison_seeds)
    goal_seeds = [ctx.seed] + [ctx.seed_for(ID, "comparison", r) for r in range(1, n_seeds)]
    jobs = [
        {
            "method": m,
            "sequence": s,
            "n_runs": cfg.goal_runs,
            "seed": goal_seed,
            "replicate": r,
            "model_dir": str(model_dir),
            "scene": scene,
            "start": (cx, cy, scene.robot.heading),
            "max_links": cfg.goal_max_links,
            "anneal_max_iter": cfg.anneal_max_iter,
            "min_distance_px": P.too_close_px().tolist(),
            "speed_noise_mm_s": speed_noise,
        }
        for r, goal_seed in enumerate(goal_seeds)
        for m in METHODS
        for s in range(cfg.goal_sequences)
    ]
    outs = ctx.map(goal_sequence, jobs, desc=f"{ID} goal runs")
    by_method: dict[str, list[dict[str, Any]]] = {m: [] for m in METHODS}
    pooled_runs: dict[str, list[dict[str, Any]]] = {m: [] for m in METHODS}
    for job, recs in zip(jobs, outs, strict=True):
        pooled_runs[job["method"]].extend(recs)
        if job["replicate"] == 0:
            by_method[job["method"]].extend(recs)
    in_range = {}
    for m in METHODS:
        recs = [r for r in by_method[m] if r["in_training_range"]]
        in_range[m] = summarise(recs) if recs else None
    return {
        "scene": scene,
        "speed_noise": speed_noise,
        "n_seeds": n_seeds,
        "by_method": by_method,
        "rows": {m: summarise(by_method[m]) for m in METHODS},
        "pooled": {m: summarise(pooled_runs[m]) for m in METHODS},
        "pooled_se": {m: standard_errors(pooled_runs[m]) for m in METHODS},
        "near_goal": {m: near_goal_failures(pooled_runs[m]) for m in METHODS},
        "in_range": in_range,
    }


def figures(ctx: RunContext, cfg: Table1Config, measured: dict[str, Any]) -> list[Figure]:
    """The executed paths and the rows beside the paper's."""
    return [
        table1_figure(ctx, cfg.scale, measured["scene"], measured["by_method"], measured["rows"])
    ]


def result(cfg: Table1Config, measured: dict[str, Any], figures: list[Figure]) -> ExperimentResult:
    """The targets, both tables and the result."""
    from anticipation.explore.protocols import P2TrainExploration

    rows, pooled, pooled_se = measured["rows"], measured["pooled"], measured["pooled_se"]
    n_seeds, speed_noise, by_method = (
        measured["n_seeds"],
        measured["speed_noise"],
        measured["by_method"],
    )
    n = rows["anneal"]["n_runs"]
    n_pooled = pooled["cem"]["n_runs"]
    near, astern = P2TrainExploration.near_px, P2TrainExploration.near_astern_px
    return ExperimentResult(
        id=ID,
        title="P2 Table 1: goal-directed movements by SA, Powell and CEM over the chain",
        values={m: rows[m] for m in METHODS}
        | {
            "goals_in_training_range": measured["in_range"],
            "share_goals_in_training_range": float(
                np.mean([r["in_training_range"] for r in by_method["anneal"]])
            ),
            "cem_speed_noise_mm_s": speed_noise,
            "pooled": {
                "goal_seeds": n_seeds,
                "rows": pooled,
                "standard_errors": pooled_se,
                "near_goal": measured["near_goal"],
            },
        },
        paper=PAPER,
        targets=targets_of(rows, pooled, n_seeds),
        figures=figures,
        tables=tables(rows, pooled, pooled_se),
        notes=P.scale_note(cfg)
        + f" {n} runs per method ({cfg.goal_sequences} sequences of {cfg.goal_runs}); "
        f"chains up to {cfg.goal_max_links} links; Carter's maxit "
        f"{cfg.anneal_max_iter}. Row definitions are in the module docstring; runs "
        "without a solution execute the lowest-cost sequence found. "
        "'goals_in_training_range' repeats the rows for the runs whose goal value lies inside "
        "the range the goal sector took in the training data (goals outside it cannot be "
        f"reached in prediction). 'table1_pooled' gives the rows over {n_seeds} goal seed(s) "
        f"({n_pooled} runs per method, mean ± standard error); the CEM target and the "
        "collision count use these pooled runs. CEM plans against the wheel-speed noise the "
        f"robot measured in the p2-train data (σ = {speed_noise:.2f} mm/s per wheel; SA and "
        "Powell minimise the nominal cost, as in P2). 'pooled.near_goal' counts how many of the "
        "pooled runs that did not end closer, or moved the wrong way, had started within "
        f"{NEAR_GOAL_PX:g} px of the goal (see near_goal_failures). Proximity penalty: "
        "predicted sector values below the "
        f"exploration's too-close thresholds ({near:g} px, {astern:g} px straight behind), "
        "weight 10.",
    )


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring): measure, draw, judge."""
    cfg = Table1Config.for_scale(ctx.scale)
    measured = measure(ctx, cfg)
    return result(cfg, measured, figures(ctx, cfg, measured))


EXPERIMENT = register(
    Experiment(
        id=ID,
        paper="p2",
        title="P2 Table 1: goal-directed action selection",
        run=run,
        stages=P.stages,
    )
)

__all__ = [
    "METHODS",
    "PAPER",
    "ROWS",
    "Table1Config",
    "goal_sequence",
    "measure",
    "measured_speed_noise",
    "near_goal_failures",
    "standard_errors",
    "summarise",
]
