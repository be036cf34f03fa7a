"""act.goal: P2's goal-directed movements executed with re-planning (issue 16, P2 §3.2).

Each run starts with the robot in the middle of P2's circle of bricks: a goal sector is drawn
among the 10 and a goal value in [50, 65] px (P2 §3.2); the robot takes an image, plans with
Powell's method on the sector chain (``simulate.goal.plan_goal``, P2 §2.6), executes the first
K = 1 link in the world (P2's camera, wheel noise ±6 mm/s), takes a new image and plans again,
until its observed goal sector is within 0.5 px of the goal (P2's resolution limit) or
``max_steps`` links were executed. Beside it (reported): the same goals executed open loop
(P2's own protocol: the whole plan from the first image). Ground truth only counts contacts.

Target (issue 16): final sector error <= 1 px in >= 80 % of the runs, 0 collisions.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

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

ID = "act.goal"
REPLAN_EVERY = 1
"""Links executed per cycle (re-planning after every 2-s link)."""
GOAL_RANGE_PX = (50.0, 65.0)
WITHIN_PX, SHARE = 1.0, 0.8


@dataclasses.dataclass(frozen=True)
class GoalConfig(P.P2Config):
    """act.goal's config: P2's shared sizes (the sector model) and the closed loop's sizes.

    Attributes:
        runs: goal runs per policy (each from the centre of the circle).
        max_links: the longest chain a plan may grow to.
        max_steps: links executed at most per run.
        replan_every: links executed per cycle before re-planning.
    """

    runs: int = 20
    max_links: int = 6
    max_steps: int = 10
    replan_every: int = REPLAN_EVERY

    PER_SCALE: ClassVar[dict[str, dict[str, Any]]] = {
        s: P.P2Config.PER_SCALE[s] | own
        for s, own in {
            "tiny": {"runs": 2, "max_links": 2, "max_steps": 2},
            "quick": {"runs": 20, "max_links": 6, "max_steps": 10},
            "paper": {"runs": 100, "max_links": 8, "max_steps": 12},
        }.items()
    }


def goal_runs(job: dict[str, Any]) -> list[dict[str, Any]]:
    """The goal runs of one policy (an executor task); every run starts at the centre."""
    from anticipation.act.episodes import goal_episode
    from anticipation.act.planners import GoalPlanner
    from anticipation.models.sector_mlp import SectorForwardModel
    from anticipation.simulate.goal import Powell
    from anticipation.world.scene import Pose

    model = SectorForwardModel.load(job["model_dir"])
    scene = job["scene"]
    out = []
    for i, (sector, target, seed) in enumerate(job["goals"]):
        planner = GoalPlanner(
            model,
            Powell(),
            int(sector),
            float(target),
            max_links=job["max_links"],
            min_distance_px=job["min_distance_px"],
            seed=int(seed),
        )
        summary, ep, _ = goal_episode(
            scene,
            planner,
            Pose(*job["start"]),
            replan_every=job["replan_every"],
            max_steps=job["max_steps"],
            seed=int(seed),
            record=job.get("record") == i,
        )
        if job.get("record") == i:
            summary["frames"] = ep.frames
        out.append(summary)
    return out


def rows(summaries: list[dict[str, Any]]) -> dict[str, Any]:
    """Share within 1 px, mean error, links executed and collisions of a policy's runs."""
    err = np.array([s["error_px"] for s in summaries])
    return {
        "runs": len(summaries),
        "within_1px_%": float(100 * np.mean(err <= WITHIN_PX)),
        "exact_%": float(100 * np.mean(err <= 0.5)),
        "mean_error_px": float(err.mean()),
        "mean_links": float(np.mean([s["steps"] for s in summaries])),
        "collisions": int(sum(s["collisions"] for s in summaries)),
    }


def measure(ctx: RunContext, cfg: GoalConfig) -> dict[str, Any]:
    """The goals, and every goal run with re-planning and open loop."""
    scene = P.circle_scene()
    cx, cy = P.circle_center(scene)
    rng = np.random.default_rng(ctx.seed_for(ID, "goals"))
    goals = [
        (int(rng.integers(0, 10)), float(rng.uniform(*GOAL_RANGE_PX)), int(rng.integers(2**31)))
        for _ in range(cfg.runs)
    ]
    base = {
        "model_dir": str(P.model_dir(ctx, cfg)),
        "scene": scene,
        "start": (cx, cy, scene.robot.heading),
        "goals": goals,
        "max_links": cfg.max_links,
        "max_steps": cfg.max_steps,
        "min_distance_px": P.too_close_px().tolist(),
    }
    jobs = [base | {"replan_every": cfg.replan_every, "record": 0}, base | {"replan_every": None}]
    closed, open_loop = ctx.map(goal_runs, jobs, desc=f"{ID} goal runs")
    frames = closed[0].pop("frames", [])
    for s in closed[1:]:
        s.pop("frames", None)
    return {
        "scene": scene,
        "goals": goals,
        "closed": closed,
        "frames": frames,
        "rows_closed": rows(closed),
        "rows_open": rows(open_loop),
    }


def figures(ctx: RunContext, cfg: GoalConfig, measured: dict[str, Any]) -> list[Figure]:
    """A GIF of the first goal run, and the top view of the first runs."""
    from anticipation.experiments.act import _outputs as draw
    from anticipation.experiments.p1 import _judgments as J

    frames, goals, closed = measured["frames"], measured["goals"], measured["closed"]
    out = []
    if frames:
        gif, rel = ctx.figure_path("act_goal_drive.gif")
        J.save_gif(gif, draw.side_by_side(frames, goal=(goals[0][0], goals[0][1])))
        out.append(
            Figure(
                rel,
                "First goal run: the true camera view (left) beside the "
                "predicted sector values that chose each link (right; goal sector "
                "red, goal value blue).",
            )
        )
    fig = draw.trajectory_figure(
        [measured["scene"]] * min(8, len(closed)),
        closed[:8],
        [
            f"sector {s['sector']} -> {s['target']:.1f} px: {s['error_px']:.2f} px"
            for s in closed[:8]
        ],
    )
    rel_png = ctx.save_figure(fig, "act_goal_trajectories.png")
    out.append(Figure(rel_png, "Top view of the first goal runs with re-planning."))
    return out


def result(cfg: GoalConfig, measured: dict[str, Any], figures: list[Figure]) -> ExperimentResult:
    """The target, the table and the result."""
    r_closed, r_open = measured["rows_closed"], measured["rows_open"]
    targets = [
        Target(
            "P2 goals from the centre of the circle, executed in the world with re-planning: "
            f"final sector error <= {WITHIN_PX:g} px in >= {SHARE:.0%} of runs, 0 collisions",
            {"within_1px_%": r_closed["within_1px_%"], "collisions": r_closed["collisions"]},
            r_closed["within_1px_%"] >= 100 * SHARE and r_closed["collisions"] == 0,
            caveat=f"{r_closed['runs']} runs at scale {cfg.scale}",
        )
    ]
    return ExperimentResult(
        id=ID,
        title="act.goal: P2's goal-directed movements with re-planning (issue 16)",
        values={"closed_loop": r_closed, "open_loop": r_open, "replan_every": cfg.replan_every},
        targets=targets,
        figures=figures,
        tables={
            "goal runs": [
                {"policy": f"re-planning, K = {cfg.replan_every}", **r_closed},
                {"policy": "open loop (P2's protocol, reported)", **r_open},
            ]
        },
        notes=P.scale_note(cfg) + " Optimiser: Powell (P2 §2.6).",
    )


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring): measure, draw, judge."""
    cfg = GoalConfig.for_scale(ctx.scale)
    measured = measure(ctx, cfg)
    return result(cfg, measured, figures(ctx, cfg, measured))


EXPERIMENT = register(
    Experiment(
        id=ID,
        paper="p2",
        title="act.goal: goal-directed movements, closed loop",
        run=run,
        stages=P.stages,
    )
)
