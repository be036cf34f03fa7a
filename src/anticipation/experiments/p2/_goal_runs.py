"""P2 §3.2's goal-directed runs in the world: one sequence per executor task (Table 1).

A run: take an image; draw a goal sector uniformly among the 10 and a goal value uniformly in
:data:`GOAL_RANGE_PX`; plan with :func:`~anticipation.simulate.goal.plan_goal`; execute the
planned commands in the simulated world (P2's camera, 2 s per link, with its speed noise); take
the final image. The robot is not moved between the runs of a sequence.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from anticipation.experiments.p2 import _circle

METHODS = ("anneal", "powell", "cem")
"""The optimisers: P2's simulated annealing and Powell, and the cross-entropy method."""
GOAL_RANGE_PX = (50.0, 65.0)
"""Goal values are drawn uniformly from this interval (P2 §3.2)."""
INTERVAL_S = 2.0
"""Duration of one link (s)."""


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
    world = _circle.world(job["scene"], seed=world_seed)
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
