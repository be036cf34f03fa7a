"""Closed-loop runs in the simulated world, scored against its ground truth.

The scoring side of the act layer: it builds a :class:`~anticipation.world.pioneer.
PioneerWorld`, puts it behind :class:`~anticipation.act.robot.SimulatedRobot`, runs
:func:`~anticipation.act.loop.drive` and only then reads the truth (poses, contacts) to score
the run. The planners it passes in never see that truth.

* :func:`pass_episode` (task ``pass``, P1 §4.2 + §5): a passage is passed when the robot's axis
  gets beyond the far side of the arrangement (:func:`~anticipation.act.robot.far_side`, which
  also ends the episode) without a contact; a dead end is recognised when the robot stops on a
  ``"dead_end"`` verdict without a contact.
* :func:`goal_episode` (task ``goal``, P2 §3.2): the final goal-sector error of a
  goal-directed movement from a start pose, executed with re-planning.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from anticipation.act.loop import Episode, drive
from anticipation.act.robot import SimulatedRobot, far_side, is_out


def _truth_summary(robot: SimulatedRobot, ep: Episode) -> dict[str, Any]:
    plan_s = [c["plan_s"] for c in ep.cycles]
    return {
        "outcome": ep.outcome,
        "steps": ep.steps,
        "cycles": len(ep.cycles),
        "prediction_steps": int(sum(c["prediction_steps"] for c in ep.cycles)),
        "plan_s_mean": float(np.mean(plan_s)) if plan_s else 0.0,
        "collisions": len(robot.truth.contacts),
        "contacts": robot.truth.contacts,
        "path": [list(map(float, p)) for p in robot.truth.poses],
        "commands": [list(c) for c in ep.commands],
        "verdicts": [c["verdict"] for c in ep.cycles],
    }


def pass_episode(
    scene: Any,
    planner: Any,
    *,
    replan_every: int | None,
    max_steps: int = 40,
    seed: Any = 0,
    speed_noise_mm_s: float = 6.0,
    record: bool = False,
    camera: Any = None,
) -> tuple[dict[str, Any], Episode, SimulatedRobot]:
    """Drive ``scene`` with ``planner`` (an ``AvoidancePlanner``) and score it.

    Returns:
        ``(summary, episode, robot)``; ``summary`` has the loop's record plus ``label``,
        ``out`` (beyond the far side), ``stopped``, ``collisions`` and ``success``.
    """
    from anticipation.sensing.retina import Retina
    from anticipation.world.pioneer import PioneerWorld

    world = PioneerWorld(scene, camera=camera, seed=seed, speed_noise_mm_s=speed_noise_mm_s)
    retina = Retina(world.camera)
    robot = SimulatedRobot(world)
    far = far_side(scene)
    ep = drive(
        robot,
        retina.process,
        planner,
        replan_every=replan_every,
        max_steps=max_steps,
        free_command=planner.forward_mm_s,
        terminated=lambda: is_out(far, robot.truth.poses[-1]),
        record=record,
    )
    out = _truth_summary(robot, ep)
    out["label"] = scene.label
    out["out"] = is_out(far, robot.truth.poses[-1])
    out["stopped"] = ep.outcome == "stopped"
    clean = out["collisions"] == 0
    if scene.label == "passage":
        out["success"] = bool(out["out"] and clean)
    elif scene.label == "dead_end":
        out["success"] = bool(out["stopped"] and clean)
    else:
        out["success"] = bool(clean)
    return out, ep, robot


def goal_episode(
    scene: Any,
    planner: Any,
    start: Any,
    *,
    replan_every: int | None,
    max_steps: int = 12,
    seed: Any = 0,
    speed_noise_mm_s: float = 6.0,
    record: bool = False,
    camera: Any = None,
) -> tuple[dict[str, Any], Episode, SimulatedRobot]:
    """Execute P2's goal from ``start`` (a ``Pose``) with ``planner`` (a ``GoalPlanner``).

    Returns:
        ``(summary, episode, robot)``; ``summary`` adds ``sector``, ``target``, ``initial``,
        ``final`` (observed px) and ``error_px`` = ``|final - target|``.
    """
    from anticipation.sensing.sectors import SectorSensor
    from anticipation.world.omnicam import p2_camera
    from anticipation.world.pioneer import PioneerWorld

    camera = p2_camera() if camera is None else camera
    world = PioneerWorld(scene, camera=camera, seed=seed, speed_noise_mm_s=speed_noise_mm_s)
    world.reset(start)
    sensor = SectorSensor(world.camera)
    robot = SimulatedRobot(world)
    initial = np.asarray(sensor.process(world.observe()), dtype=np.float64)
    ep = drive(
        robot,
        lambda rgb: np.asarray(sensor.process(rgb), dtype=np.float64),
        planner,
        replan_every=replan_every,
        max_steps=max_steps,
        record=record,
    )
    final = np.asarray(sensor.process(robot.observe()), dtype=np.float64)
    k = planner.sector
    out = _truth_summary(robot, ep)
    out.update(
        sector=k,
        target=planner.target,
        initial=float(initial[k]),
        final=float(final[k]),
        error_px=float(abs(final[k] - planner.target)),
    )
    return out, ep, robot
