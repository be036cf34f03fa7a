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

ID = "act.goal"
REPLAN_EVERY = 1
"""Links executed per cycle (re-planning after every 2-s link)."""
SIZES = {
    "tiny": {"runs": 2, "max_links": 2, "max_steps": 2},
    "quick": {"runs": 20, "max_links": 6, "max_steps": 10},
    "paper": {"runs": 100, "max_links": 8, "max_steps": 12},
}
GOAL_RANGE_PX = (50.0, 65.0)
WITHIN_PX, SHARE = 1.0, 0.8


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


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring)."""
    from anticipation.experiments.act import _outputs as draw
    from anticipation.experiments.p1 import _judgments as J

    size = P.sizes(ctx) | SIZES[ctx.scale]
    scene = P.circle_scene()
    cx, cy = P.circle_center(scene)
    rng = np.random.default_rng(ctx.seed_for(ID, "goals"))
    goals = [
        (int(rng.integers(0, 10)), float(rng.uniform(*GOAL_RANGE_PX)), int(rng.integers(2**31)))
        for _ in range(size["runs"])
    ]
    base = {
        "model_dir": str(P.model_dir(ctx)),
        "scene": scene,
        "start": (cx, cy, scene.robot.heading),
        "goals": goals,
        "max_links": size["max_links"],
        "max_steps": size["max_steps"],
        "min_distance_px": P.too_close_px().tolist(),
    }
    jobs = [base | {"replan_every": REPLAN_EVERY, "record": 0}, base | {"replan_every": None}]
    closed, open_loop = ctx.map(goal_runs, jobs, desc=f"{ID} goal runs")
    r_closed, r_open = rows(closed), rows(open_loop)
    targets = [
        Target(
            "P2 goals from the centre of the circle, executed in the world with re-planning: "
            f"final sector error <= {WITHIN_PX:g} px in >= {SHARE:.0%} of runs, 0 collisions",
            {"within_1px_%": r_closed["within_1px_%"], "collisions": r_closed["collisions"]},
            r_closed["within_1px_%"] >= 100 * SHARE and r_closed["collisions"] == 0,
            caveat=f"{r_closed['runs']} runs at scale {ctx.scale}",
        )
    ]
    frames = closed[0].pop("frames", [])
    for s in closed[1:]:
        s.pop("frames", None)
    figures = []
    if frames:
        gif, rel = ctx.figure_path("act_goal_drive.gif")
        J.save_gif(gif, draw.side_by_side(frames, goal=(goals[0][0], goals[0][1])))
        figures.append(
            Figure(
                rel,
                "First goal run: the true camera view (left) beside the "
                "predicted sector values that chose each link (right; goal sector "
                "red, goal value blue).",
            )
        )
    fig = draw.trajectory_figure(
        [scene] * min(8, len(closed)),
        closed[:8],
        [
            f"sector {s['sector']} -> {s['target']:.1f} px: {s['error_px']:.2f} px"
            for s in closed[:8]
        ],
    )
    rel_png = ctx.save_figure(fig, "act_goal_trajectories.png")
    figures.append(Figure(rel_png, "Top view of the first goal runs with re-planning."))
    return ExperimentResult(
        id=ID,
        title="act.goal: P2's goal-directed movements with re-planning (issue 16)",
        values={"closed_loop": r_closed, "open_loop": r_open, "replan_every": REPLAN_EVERY},
        targets=targets,
        figures=figures,
        tables={
            "goal runs": [
                {"policy": f"re-planning, K = {REPLAN_EVERY}", **r_closed},
                {"policy": "open loop (P2's protocol, reported)", **r_open},
            ]
        },
        notes=P.scale_note(ctx) + " Optimiser: Powell (P2 §2.6).",
    )


EXPERIMENT = register(
    Experiment(id=ID, paper="p2", title="act.goal: goal-directed movements, closed loop", run=run)
)
