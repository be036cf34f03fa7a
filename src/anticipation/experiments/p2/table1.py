"""P2 Table 1: goal-directed movements planned on the chain and executed in the world (P2 §3.2).

Protocol (P2 §3.2, issue 5): two sequences of runs per optimiser; each sequence starts with the
robot in the middle of the circle, and the robot is not moved between runs. A run: take an
image; draw a goal sector uniformly among the 10 and a goal value uniformly in [50, 65] px; plan
with :func:`~anticipation.simulate.goal.plan_goal` (chain grown from one link until the predicted
value is within 0.5 px, all speeds starting at zero); execute the planned commands in the
simulated world (:class:`~anticipation.world.pioneer.PioneerWorld` with P2's camera,
:func:`~anticipation.sensing.sectors.p2_camera`; 2 s per link, with its speed noise); take the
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
(the reading of the row's label that this module used until 2026-12-17).

The optimiser comparison (CEM against the better of SA and Powell) is a comparison of three
methods that all reach the goal in prediction, so what separates them in the world is model and
execution error, and 100 runs move a row by about ±5 points. At paper scale it is therefore
judged on the runs of ``comparison_seeds`` goal seeds pooled (the protocol above repeated with
new goals, world noise and annealing draws; the first seed's runs are the table), and each pooled
row is reported with its standard error (:func:`standard_errors`). Two of the rows pull in
opposite directions: a longer chain lowers *mean squared error/link* at the same final error, and
raises *mean number of links*; the final squared error itself is reported beside the rows (not
a paper row). CEM plans against the wheel-speed noise the robot measured in its p2-train data
(:func:`measured_speed_noise`; SA and Powell minimise the nominal cost, as in P2).

Measured at paper scale (2026-12-17, 8 × 100 runs per method, pooled, ± one standard error;
*closer* as P2 defines it), SA / Powell / CEM:

* seed 0: exact hits 45.9 / 48.1 / 50.9 % (± 1.8); within one pixel 76.1 / 74.9 / 78.5 % (± 1.5);
  closer 94.3 / 92.6 / 94.5 % (± 0.9); right direction 97.3 / 95.5 / 97.9 % (± 0.6); error per
  link 0.446 / 0.541 / 0.445 px² (± 0.03); links 2.06 / 1.93 / 1.92 (± 0.04); final squared
  error 0.86 / 0.92 / 0.81 px² (± 0.06). Every target met; CEM by 0.25 points on closer and by
  0.0001 px² on error per link, i.e. ties.
* seed 1 (new data, model and goals): CEM ahead on exact hits (51.3 vs 48.5 %), within one pixel
  (78.3 vs 74.5 %), error per link (0.462 vs 0.560 px²) and final error (0.81 vs 0.91 px²),
  behind on closer (91.1 vs 92.1 %) and right direction (94.9 vs 96.1 %), level on links
  (1.864 vs 1.861): the comparison misses.
* seed 2: CEM ahead on exact hits, within one pixel, closer, error per link (0.408 vs 0.519) and
  links (1.76 vs 1.79), behind on right direction (96.1 vs 96.5 %): the comparison misses; SA's
  seed-2 table (its first 100 runs) has right direction 90 % against P2's 91 %.

The comparison is against the *better* of two noisy estimates, so a method exactly as good as SA
and Powell passes a row only about one time in three; over the three seeds CEM's pooled right
direction averages 96.3 % (SA 96.3 %, Powell 95.7 %). Plain CEM (nominal cost, seed 0, session of
2026-12-14): level with SA and Powell within about one standard error (the three optimisers all
reach the goal in prediction to 0.03 px; what separates them in the world is model and
execution error). The "closer" and "right direction" failures are mostly runs that started
within 1 px of the goal (:func:`near_goal_failures`): of the wrong-direction runs SA / Powell /
CEM, 21 of 22, 32 of 36, 15 of 17 (seed 0), 24 of 31, 34 of 39, 33 of 41 (seed 1), 32 of 35,
26 of 28, 29 of 31 (seed 2), with 74–106 near-goal starts of 800.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from anticipation.experiments.base import (
    Experiment,
    ExperimentResult,
    Figure,
    RunContext,
    Target,
    register,
)
from anticipation.experiments.p2 import _pipeline as P

ID = "p2.table1"
METHODS = ("anneal", "powell", "cem")
LABELS = {"anneal": "Sim. Anneal.", "powell": "Powell", "cem": "CEM"}
GOAL_RANGE_PX = (50.0, 65.0)
"""Goal values are drawn uniformly from this interval (P2 §3.2)."""
EXACT_PX = 0.5
"""A final value within this distance of the goal counts as an exact hit."""
INTERVAL_S = 2.0

ROWS: tuple[tuple[str, str, bool], ...] = (
    ("found", "Found solution (%)", True),
    ("exact", "Exact hits (%)", True),
    ("within_one", "Close within one pixel (%)", True),
    ("closer", "Closer to goal (%)", True),
    ("right_direction", "Right direction (%)", True),
    ("mse_per_link", "Mean squared error/link (px²)", False),
    ("mean_links", "Mean number of links", False),
)
"""(key, label, higher is better)."""
FINAL_ERROR_ROW = ("mse", "Mean squared error, not per link (px², not a paper row)", False)
"""Reported beside :data:`ROWS` in the pooled comparison; not one of P2's rows."""

PAPER: dict[str, dict[str, float]] = {
    "anneal": {
        "found": 99.0,
        "exact": 18.0,
        "within_one": 41.0,
        "closer": 85.0,
        "right_direction": 91.0,
        "mse_per_link": 4.4,
        "mean_links": 2.8,
        "collisions": 0,
    },
    "powell": {
        "found": 96.0,
        "exact": 15.0,
        "within_one": 46.0,
        "closer": 83.0,
        "right_direction": 91.0,
        "mse_per_link": 2.6,
        "mean_links": 2.5,
        "collisions": 0,
    },
}
"""P2 Table 1 (100 runs per method)."""


def _optimizer(method: str, anneal_max_iter: int, speed_noise_mm_s: float = 0.0) -> Any:
    from anticipation.simulate.goal import CrossEntropy, FastAnnealing, Powell

    if method == "anneal":
        return FastAnnealing(max_iter=anneal_max_iter)
    if method == "powell":
        return Powell()
    return CrossEntropy(execution_noise_mm_s=speed_noise_mm_s)


def measured_speed_noise(ds: Any) -> float:
    """σ of the wheel-speed error (measured − commanded, both wheels) in an exploration dataset.

    What the robot itself measured while exploring (its odometry against its commands): the
    noise level CEM plans against (:class:`~anticipation.simulate.goal.CrossEntropy`).
    """
    err = np.asarray(ds.executed, dtype=np.float64) - np.asarray(ds.commands, dtype=np.float64)
    return float(err.std()) if err.size else 0.0


def goal_sequence(job: dict[str, Any]) -> list[dict[str, Any]]:
    """Run one sequence of goal-directed runs in the world; return one record per run.

    Args:
        job: ``method``, ``sequence`` (index), ``n_runs``, ``seed``, ``model_dir``, ``scene``,
            ``start`` (x, y, heading of the sequence's first pose), ``max_links``,
            ``anneal_max_iter``, ``min_distance_px`` (proximity thresholds, [10] px),
            ``speed_noise_mm_s`` (the noise CEM plans against, :func:`measured_speed_noise`).
    """
    from anticipation.models.sector_mlp import SectorForwardModel
    from anticipation.sensing.sectors import SectorSensor
    from anticipation.simulate.goal import plan_goal
    from anticipation.world.scene import Pose

    model = SectorForwardModel.load(job["model_dir"])
    m_index = METHODS.index(job["method"])
    world_seed = int(
        np.random.default_rng([job["seed"], 9, job["sequence"], m_index]).integers(2**31)
    )
    goals = np.random.default_rng([job["seed"], 7, job["sequence"]])
    planner_rng = np.random.default_rng([job["seed"], 8, job["sequence"], m_index])
    world = P.world(job["scene"], seed=world_seed)
    sensor = SectorSensor(world.camera)
    world.reset(Pose(*job["start"]))
    optimizer = _optimizer(job["method"], job["anneal_max_iter"], job["speed_noise_mm_s"])
    records = []
    for run_index in range(job["n_runs"]):
        sector = int(goals.integers(0, 10))
        target = float(goals.uniform(*GOAL_RANGE_PX))
        start = np.asarray(sensor.process(world.observe()), dtype=np.float64)
        plan = plan_goal(
            model,
            start,
            sector,
            target,
            optimizer,
            seed=planner_rng,
            max_links=job["max_links"],
            min_distance_px=job["min_distance_px"],
        )
        path = [(world.pose.x, world.pose.y, world.pose.heading)]
        contact = False
        for vl, vr in plan.commands:
            res = world.step(float(vl), float(vr), INTERVAL_S)
            contact = contact or bool(res.contact)
            path.append((world.pose.x, world.pose.y, world.pose.heading))
        final = np.asarray(sensor.process(world.observe()), dtype=np.float64)
        records.append(
            {
                "run": run_index,
                "sector": sector,
                "target": target,
                "initial": float(start[sector]),
                "final": float(final[sector]),
                "predicted": float(plan.predicted[-1, sector]),
                "found": bool(plan.found),
                "n_links": int(plan.n_links),
                "commands": plan.commands.tolist(),
                "prediction_mse_per_sector": float(np.mean((plan.predicted[-1] - final) ** 2)),
                "contact": contact,
                "path": path,
                "n_evals": int(plan.n_evals),
                "in_training_range": bool(
                    model.sensor_min_[sector] <= target <= model.sensor_max_[sector]
                ),
            }
        )
    return records


def _run_arrays(records: list[dict[str, Any]]) -> tuple[np.ndarray, ...]:
    """``(target, initial, final, links, found)`` of run records, one entry per run."""
    return (
        np.array([r["target"] for r in records]),
        np.array([r["initial"] for r in records]),
        np.array([r["final"] for r in records]),
        np.array([r["n_links"] for r in records], dtype=float),
        np.array([r["found"] for r in records]),
    )


def _closer_and_right(t: np.ndarray, i: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, ...]:
    """Per run, P2 §3.2's rows *closer to goal* and *right direction*.

    Closer: the final value is nearer the goal than it is to the initial value.
    Right direction: the value changed in the direction of the goal.
    """
    return np.abs(f - t) < np.abs(f - i), np.sign(f - i) == np.sign(t - i)


def summarise(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Table 1's rows (percentages, px², links) and the collision count from run records."""
    t, i, f, links, found = _run_arrays(records)
    err = np.abs(f - t)
    closer, right = _closer_and_right(t, i, f)
    pct = lambda mask: 100.0 * float(np.mean(mask))  # noqa: E731
    return {
        "found": pct(found),
        "exact": pct(err < EXACT_PX),
        "within_one": pct(err <= 1.0),
        "closer": pct(closer),
        "right_direction": pct(right),
        # not a paper row: ended closer to the goal than it started (module docstring)
        "closer_than_start": pct(np.abs(f - t) < np.abs(i - t)),
        "mse_per_link": float(np.mean((f - t) ** 2 / links)),
        # not a paper row: the final squared error itself, which dividing by the number of
        # links hides (a longer chain lowers the per-link row at the same final error)
        "mse": float(np.mean((f - t) ** 2)),
        "mean_links": float(links[found].mean()) if found.any() else float("nan"),
        "collisions": int(sum(r["contact"] for r in records)),
        # a robot left touching a brick often stays pinned there, so its next runs collide too;
        # an episode is a colliding run whose predecessor in the sequence did not collide
        "contact_episodes": int(
            sum(
                r["contact"] and not (k > 0 and prev["contact"] and prev["run"] == r["run"] - 1)
                for k, (prev, r) in enumerate(zip([None, *records[:-1]], records, strict=True))
            )
        ),
        "prediction_mse_per_sector_per_link": float(
            np.mean([r["prediction_mse_per_sector"] / r["n_links"] for r in records])
        ),
        "n_runs": len(records),
    }


def standard_errors(records: list[dict[str, Any]]) -> dict[str, float]:
    """Standard error of each row of :func:`summarise` (binomial for the percentages)."""
    t, _, f, links, found = _run_arrays(records)
    rows = summarise(records)
    n = len(records)
    out = {
        key: 100.0 * float(np.sqrt(rows[key] / 100.0 * (1.0 - rows[key] / 100.0) / n))
        for key in ("found", "exact", "within_one", "closer", "right_direction")
    }
    per_link = (f - t) ** 2 / links
    out["mse_per_link"] = float(per_link.std(ddof=1) / np.sqrt(n)) if n > 1 else float("nan")
    sq = (f - t) ** 2
    out["mse"] = float(sq.std(ddof=1) / np.sqrt(n)) if n > 1 else float("nan")
    k = int(found.sum())
    out["mean_links"] = float(links[found].std(ddof=1) / np.sqrt(k)) if k > 1 else float("nan")
    return out


NEAR_GOAL_PX = 1.0
"""A run *starts near the goal* when its initial value is within this of the goal value."""


def near_goal_failures(records: list[dict[str, Any]]) -> dict[str, int]:
    """How many of the "closer" and "right direction" failures started near the goal.

    A run whose initial value is already within ``NEAR_GOAL_PX`` of the goal needs a change
    smaller than the world's execution error, so whether it ends closer, or moves the value the
    right way, is mostly chance. The number of such runs differs between optimisers, since the
    robot is not moved back between runs and each optimiser's path sets the next start.
    """
    t, i, f, _, _ = _run_arrays(records)
    near = np.abs(i - t) < NEAR_GOAL_PX
    closer, right = _closer_and_right(t, i, f)
    not_closer, wrong = ~closer, ~right
    return {
        "runs": len(records),
        "runs_starting_near_goal": int(near.sum()),
        "not_closer": int(not_closer.sum()),
        "not_closer_starting_near_goal": int((not_closer & near).sum()),
        "wrong_direction": int(wrong.sum()),
        "wrong_direction_starting_near_goal": int((wrong & near).sum()),
    }


def _at_least_as_good(measured: dict[str, float], reference: dict[str, float]) -> dict[str, bool]:
    out = {}
    for key, _, higher in ROWS:
        m, ref = measured[key], reference[key]
        out[key] = bool(np.isfinite(m) and (m >= ref if higher else m <= ref))
    return out


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring)."""
    size = P.sizes(ctx)
    model_dir = P.model_dir(ctx)
    scene = P.circle_scene()
    cx, cy = P.circle_center(scene)
    speed_noise = measured_speed_noise(P.load(ctx, "p2-train"))
    n_seeds = int(size["comparison_seeds"])
    goal_seeds = [ctx.seed] + [ctx.seed_for(ID, "comparison", r) for r in range(1, n_seeds)]
    jobs = [
        {
            "method": m,
            "sequence": s,
            "n_runs": size["goal_runs"],
            "seed": goal_seed,
            "replicate": r,
            "model_dir": str(model_dir),
            "scene": scene,
            "start": (cx, cy, scene.robot.heading),
            "max_links": size["goal_max_links"],
            "anneal_max_iter": size["anneal_max_iter"],
            "min_distance_px": P.too_close_px().tolist(),
            "speed_noise_mm_s": speed_noise,
        }
        for r, goal_seed in enumerate(goal_seeds)
        for m in METHODS
        for s in range(size["goal_sequences"])
    ]
    outs = ctx.map(goal_sequence, jobs, desc=f"{ID} goal runs")
    by_method: dict[str, list[dict[str, Any]]] = {m: [] for m in METHODS}
    pooled_runs: dict[str, list[dict[str, Any]]] = {m: [] for m in METHODS}
    for job, recs in zip(jobs, outs, strict=True):
        pooled_runs[job["method"]].extend(recs)
        if job["replicate"] == 0:
            by_method[job["method"]].extend(recs)
    rows = {m: summarise(by_method[m]) for m in METHODS}
    pooled = {m: summarise(pooled_runs[m]) for m in METHODS}
    pooled_se = {m: standard_errors(pooled_runs[m]) for m in METHODS}
    in_range = {}
    for m in METHODS:
        recs = [r for r in by_method[m] if r["in_training_range"]]
        in_range[m] = summarise(recs) if recs else None

    targets = []
    for m in ("anneal", "powell"):
        ok = _at_least_as_good(rows[m], PAPER[m])
        targets.append(
            Target(
                f"Table 1, {LABELS[m]}: every row at least as good as the paper's",
                {k: rows[m][k] for k, _, _ in ROWS} | {"rows_met": ok},
                all(ok.values()),
                paper={k: PAPER[m][k] for k, _, _ in ROWS},
                basis="paper",
            )
        )
    better = {
        key: (max if higher else min)(pooled["anneal"][key], pooled["powell"][key])
        for key, _, higher in (*ROWS, FINAL_ERROR_ROW)
    }
    ok_cem = _at_least_as_good(pooled["cem"], better)
    n_pooled = pooled["cem"]["n_runs"]
    targets.append(
        Target(
            "Table 1, CEM: every row at least as good as the better of SA and Powell, all three "
            f"on the same {n_pooled} goals per method ({n_seeds} goal "
            f"seed{'s' if n_seeds > 1 else ''}, pooled)",
            {k: pooled["cem"][k] for k, _, _ in ROWS}
            | {"better_of_sa_powell": {k: better[k] for k, _, _ in ROWS}, "rows_met": ok_cem},
            all(ok_cem.values()),
            paper=None,
        )
    )
    collisions = sum(pooled[m]["collisions"] for m in METHODS)
    targets.append(
        Target("no collisions (all methods)", collisions, collisions == 0, paper=0, basis="paper")
    )

    table = []
    for key, label, _ in ROWS:
        table.append(
            {
                "row": label,
                "paper SA": PAPER["anneal"][key],
                "paper Powell": PAPER["powell"][key],
                "SA": rows["anneal"][key],
                "Powell": rows["powell"][key],
                "CEM": rows["cem"][key],
            }
        )
    table.append(
        {
            "row": "Collisions",
            "paper SA": 0,
            "paper Powell": 0,
            "SA": rows["anneal"]["collisions"],
            "Powell": rows["powell"]["collisions"],
            "CEM": rows["cem"]["collisions"],
        }
    )
    pooled_table = [
        {
            "row": label,
            **{LABELS[m]: f"{pooled[m][key]:.3g} ± {pooled_se[m][key]:.2g}" for m in METHODS},
            "CEM − better": f"{pooled['cem'][key] - better[key]:+.3g}",
        }
        for key, label, _ in (*ROWS, FINAL_ERROR_ROW)
    ]
    figures = [_figure(ctx, scene, by_method, rows)]
    n = rows["anneal"]["n_runs"]
    from anticipation.explore.protocols import P2TrainExploration

    near, astern = P2TrainExploration.near_px, P2TrainExploration.near_astern_px
    return ExperimentResult(
        id=ID,
        title="P2 Table 1: goal-directed movements by SA, Powell and CEM over the chain",
        values={m: rows[m] for m in METHODS}
        | {
            "goals_in_training_range": in_range,
            "share_goals_in_training_range": float(
                np.mean([r["in_training_range"] for r in by_method["anneal"]])
            ),
            "cem_speed_noise_mm_s": speed_noise,
            "pooled": {
                "goal_seeds": n_seeds,
                "rows": pooled,
                "standard_errors": pooled_se,
                "near_goal": {m: near_goal_failures(pooled_runs[m]) for m in METHODS},
            },
        },
        paper=PAPER,
        targets=targets,
        figures=figures,
        tables={"table1": table, "table1_pooled": pooled_table},
        notes=P.scale_note(ctx)
        + f" {n} runs per method ({size['goal_sequences']} sequences of {size['goal_runs']}); "
        f"chains up to {size['goal_max_links']} links; Carter's maxit "
        f"{size['anneal_max_iter']}. Row definitions are in the module docstring; runs "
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


def _figure(ctx: RunContext, scene: Any, by_method: dict, rows: dict) -> Figure:
    plt = P.pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8))
    ax = axes[0]
    P.draw_circle(ax, scene)
    colors = {"anneal": "tab:blue", "powell": "tab:orange", "cem": "tab:green"}
    for m in METHODS:
        for rec in by_method[m][:10]:
            xy = np.array(rec["path"])[:, :2]
            ax.plot(xy[:, 0], xy[:, 1], "-", color=colors[m], lw=1, alpha=0.7)
            ax.plot(xy[-1, 0], xy[-1, 1], ".", color=colors[m])
        ax.plot([], [], "-", color=colors[m], label=LABELS[m])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("executed paths (first runs of each method)")
    ax.legend(fontsize=7)
    ax = axes[1]
    keys = [k for k, _, higher in ROWS if higher]
    x = np.arange(len(keys))
    w = 0.16
    bars = [
        ("paper SA", PAPER["anneal"], colors["anneal"], 0.35),
        ("paper Powell", PAPER["powell"], colors["powell"], 0.35),
        ("SA", rows["anneal"], colors["anneal"], 1.0),
        ("Powell", rows["powell"], colors["powell"], 1.0),
        ("CEM", rows["cem"], colors["cem"], 1.0),
    ]
    for j, (name, vals, color, alpha) in enumerate(bars):
        ax.bar(x + (j - 2) * w, [vals[k] for k in keys], w, label=name, color=color, alpha=alpha)
    ax.set_xticks(x, [k.replace("_", " ") for k in keys], rotation=20, fontsize=8)
    ax.set_ylabel("% of runs")
    ax.set_title(f"Table 1 rows ({ctx.scale} scale)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    rel = ctx.save_figure(fig, "p2_table1.png", dpi=120)
    return Figure(
        rel,
        "P2 Table 1 / Fig. 12: the paper's SA and Powell rows beside this run's SA, Powell and "
        "CEM; left, the robot's executed paths in the circle (cf. Fig. 12).",
    )


EXPERIMENT = register(
    Experiment(id=ID, paper="p2", title="P2 Table 1: goal-directed action selection", run=run)
)
