"""P2 Fig. 13: finding the centre of the circle by mental rotation (P2 §2.7, §3.3).

The robot is put at random positions concentrated near the circle's centre (radius ``0.30 m ×
U²``, uniform direction) with random headings, and additionally at the exact centre with
evenly spaced headings. From one image at each pose it imagines five turns left and five right
(:func:`~anticipation.simulate.rotation.judge_center`); the variance of the 11 frontal values
below 1 px² means "centre". P2: among positions classified as centre, the largest distance from
the centre was 10 cm.

Targets (issues 5 and 14): some random poses are classified as centre (P2 reports positive
classifications) and every random pose classified as centre lies within 10 cm of it; the exact
centre classified as centre for every heading tried (at least 8). The exact-centre poses are
kept out of the random poses' statistics and reported apart.

Also reported: P2 §2.7's rotation as the simulated robot turns it. P2: "Five steps at this speed
corresponded to a rotation of 72°" (five 2 s steps at ``v_L = -v_R = 40`` mm/s); the simulated
Pioneer's kinematics (``world.robot.arc``, effective wheel separation ``W_EFF``) turn it by
:func:`world_rotation_deg`.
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
    Target,
    register,
)
from anticipation.experiments.p2 import _pipeline as P
from anticipation.experiments.p2._center_figures import center_figure
from anticipation.simulate.rotation import judge_center

ID = "p2.fig13"
RADIUS_M = 0.30
"""Largest distance of the random positions from the centre."""
PAPER_MAX_CENTER_DIST_M = 0.10
POSES_PER_JOB = 8
"""Poses observed per :meth:`RunContext.map` task (each task builds one world and sensor)."""


@dataclasses.dataclass(frozen=True)
class Fig13Config(P.P2Config):
    """Fig. 13's config: P2's shared sizes and the pose protocol.

    ``rotation_positions`` random poses and ``center_headings`` headings at the exact centre.

    Attributes:
        radius_m: largest distance of the random positions from the centre.
        poses_per_job: poses observed per executor task.
    """

    radius_m: float = RADIUS_M
    poses_per_job: int = POSES_PER_JOB


def world_rotation_deg() -> float:
    """Degrees the simulated robot turns in P2 §2.7's five imagined steps (P2: 72°).

    The commanded speeds of :func:`~anticipation.simulate.rotation.rotation_commands` (left
    turn), executed noise-free by the world's kinematics, 2 s per step.
    """
    from anticipation.simulate.rotation import rotation_commands
    from anticipation.world.robot import INTERVAL_S, arc
    from anticipation.world.scene import Pose

    pose = Pose(0.0, 0.0, 0.0)
    for vl, vr in rotation_commands()[0]:
        pose = arc(pose, float(vl), float(vr), INTERVAL_S)
    return float(np.degrees(pose.heading))


def random_pose_target(dist: np.ndarray, is_center: np.ndarray) -> Target:
    """P2's result on the random poses: some classified centre, none of them beyond 10 cm.

    Args:
        dist: [R] distances (m) of the random poses from the centre.
        is_center: [R] bool, the verdicts.
    """
    dist, is_center = np.asarray(dist, float), np.asarray(is_center, bool)
    beyond = int(np.sum(is_center & (dist > PAPER_MAX_CENTER_DIST_M)))
    return Target(
        "random poses are classified as centre (at least one) and every random pose "
        "classified as centre lies within 10 cm of the centre (none beyond)",
        {
            "classified centre": int(is_center.sum()),
            "of which beyond 10 cm": beyond,
            "largest distance m": float(dist[is_center].max()) if is_center.any() else None,
        },
        bool(is_center.any() and beyond == 0),
        paper={"largest distance m": PAPER_MAX_CENTER_DIST_M},
    )


def observe_poses(job: dict[str, Any]) -> np.ndarray:
    """Sector observations [P, 10] of the robot at ``job["poses"]`` (x, y, heading) in the scene."""
    from anticipation.sensing.sectors import SectorSensor
    from anticipation.world.scene import Pose

    world = P.world(job["scene"], seed=job["seed"])
    sensor = SectorSensor(world.camera)
    out = []
    for x, y, h in job["poses"]:
        world.reset(Pose(float(x), float(y), float(h)))
        out.append(np.asarray(sensor.process(world.observe()), dtype=np.float64))
    return np.stack(out)


def poses(
    ctx: RunContext, center: tuple[float, float], cfg: Fig13Config | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """``(random poses [R, 3], centre poses [H, 3])`` as (x m, y m, heading rad)."""
    cfg = Fig13Config.for_scale(ctx.scale) if cfg is None else cfg
    rng = np.random.default_rng([ctx.seed, 13])
    n = cfg.rotation_positions
    r = cfg.radius_m * rng.uniform(0, 1, n) ** 2
    phi = rng.uniform(0, 2 * np.pi, n)
    heading = rng.uniform(-np.pi, np.pi, n)
    rand = np.stack([center[0] + r * np.cos(phi), center[1] + r * np.sin(phi), heading], 1)
    h = cfg.center_headings
    hs = np.arange(h) * 2 * np.pi / h
    cen = np.stack([np.full(h, center[0]), np.full(h, center[1]), hs], 1)
    return rand, cen


def measure(ctx: RunContext, cfg: Fig13Config) -> dict[str, Any]:
    """The verdicts, variances and distances of the random and exact-centre poses."""
    model = P.model(ctx, cfg)
    scene = P.circle_scene()
    center = P.circle_center(scene)
    rand, cen = poses(ctx, center, cfg)
    all_poses = np.concatenate([rand, cen])
    chunks = np.array_split(np.arange(len(all_poses)), max(1, len(all_poses) // cfg.poses_per_job))
    jobs = [
        {"scene": scene, "seed": ctx.seed * 1000 + i, "poses": all_poses[idx].tolist()}
        for i, idx in enumerate(chunks)
    ]
    sensors = np.concatenate(ctx.map(observe_poses, jobs, desc=f"{ID} observe"))
    j = judge_center(model, sensors, front_sector=P.FRONT_SECTOR)
    return {
        "scene": scene,
        "center": center,
        "rand": rand,
        "judgment": j,
        "dist": np.hypot(all_poses[:, 0] - center[0], all_poses[:, 1] - center[1]),
        "is_center": np.asarray(j.is_center, bool),
        "rotation_deg": world_rotation_deg(),
    }


def figures(ctx: RunContext, cfg: Fig13Config, measured: dict[str, Any]) -> list[Figure]:
    """The random poses (circled when judged centre) and some imagined frontal values."""
    return [center_figure(ctx, measured)]


def result(cfg: Fig13Config, measured: dict[str, Any], figures: list[Figure]) -> ExperimentResult:
    """The random-pose and exact-centre targets, and the result."""
    j, dist, is_c = measured["judgment"], measured["dist"], measured["is_center"]
    n_rand = len(measured["rand"])
    rc, rd = is_c[:n_rand], dist[:n_rand]  # the random poses only
    max_in = float(rd[rc].max()) if rc.any() else None
    min_out = float(rd[~rc].min()) if (~rc).any() else None
    beyond = int(np.sum(rc & (rd > PAPER_MAX_CENTER_DIST_M)))
    centre_ok = is_c[n_rand:]
    targets = [
        random_pose_target(rd, rc),
        Target(
            "the exact centre is classified as centre for every heading tried (at least 8)",
            {"classified": int(centre_ok.sum()), "headings": int(centre_ok.size)},
            bool(centre_ok.all() and centre_ok.size >= 8),
            paper="centre",
        ),
    ]
    return ExperimentResult(
        id=ID,
        title="P2 Fig. 13: centre of the circle by mental rotation",
        values={
            "n_random_positions": n_rand,
            "n_center_headings": int(centre_ok.size),
            "classified_center_random": int(rc.sum()),
            "classified_center_random_beyond_10cm": beyond,
            "max_dist_classified_center_m": max_in,
            "min_dist_not_classified_m": min_out,
            "center_headings_classified_center": int(centre_ok.sum()),
            "rotation_deg_five_steps_world": measured["rotation_deg"],
            "variance_px2": j.variance.tolist(),
            "distance_m": dist.tolist(),
            "center_heading_variance_px2": j.variance[n_rand:].tolist(),
        },
        paper={
            "n_random_positions": 20,
            "max_dist_classified_center_m": 0.10,
            "rotation_deg_five_steps_world": 72.0,
        },
        targets=targets,
        figures=figures,
        notes=P.scale_note(cfg)
        + f" Random positions at radius {cfg.radius_m} m × U² from the centre (mean of the brick "
        "centres); the distance statistics are over the random poses only, the exact-centre "
        "poses (distance 0) are counted apart. P2 §2.7's five imagined 2 s turns at 40 mm/s "
        f"turn the simulated robot by {measured['rotation_deg']:.1f}° (P2: 72°).",
    )


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring): measure, draw, judge."""
    cfg = Fig13Config.for_scale(ctx.scale)
    measured = measure(ctx, cfg)
    return result(cfg, measured, figures(ctx, cfg, measured))


EXPERIMENT = register(
    Experiment(
        id=ID,
        paper="p2",
        title="P2 Fig. 13: mental rotation finds the centre",
        run=run,
        stages=P.stages,
    )
)
