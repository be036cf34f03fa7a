"""P2 Fig. 12: two typical goal-directed movements planned on the chain (P2 §3.2).

P2 §3.2: "In example A, the goal was to make the sector in the back right (number 4 in Fig. 5)
attain a low value (e.g. 50 pixels). The robot moved backward in a rightward curve. In example B,
the front sector should attain a low value. Thus, the robot moved from the middle of the circle
straight toward the obstacles."

Protocol. Both examples start in the middle of the circle (P2 states it for B; for A it is this
module's choice) at the scene's heading, with the goal value 50 px: A in sector 4 (back right,
SectorSensor's numbering, which follows P2's), B in sector 0 (front). The plan is P2's (§2.6,
:func:`~anticipation.simulate.goal.plan_goal`): simulated annealing over a chain grown from one
link until the predicted goal-sector value is within 0.5 px, speeds limited to ±60 mm/s, the
proximity penalty at the exploration's too-close distances, Table 1's sizes per scale. The plan
is executed in the simulated world (P2's camera, 2 s per link, wheel-speed noise) and the
sectors are read after every link. Reported per example: commands, predicted and measured
goal-sector values per link, the net displacement in the start pose's frame (forward, left) and
the heading change.

Targets, as P2 describes the movements: A moves backward and to the right, read as the net
displacement's bearing in the start frame (atan2(left, forward), 0° ahead, + left) lying in
[−162°, −90°], i.e. behind the robot and right of the straight-back sector 5 (±18° around 180°);
B moves forward (forward displacement > 0) with a heading change of at most 15° (this module's
reading of "straight"); in both the final goal-sector value is closer to the goal than to the
start value (P2's *closer*, as in Table 1).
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

ID = "p2.fig12"
EXAMPLES = {"A": (4, 50.0), "B": (P.FRONT_SECTOR, 50.0)}
"""Example -> (goal sector, goal value px)."""
STRAIGHT_DEG = 15.0
BACK_RIGHT_DEG = (-162.0, -90.0)
"""Bearings of a backward-rightward displacement: right of sector 5 (straight back, ±18°)."""
INTERVAL_S = 2.0
"""Duration of one link (s)."""


@dataclasses.dataclass(frozen=True)
class Fig12Config(P.P2Config):
    """Fig. 12's config: P2's shared sizes (Table 1's planner sizes) and the link duration.

    Attributes:
        interval_s: duration of one executed link, default P2's 2 s.
    """

    interval_s: float = INTERVAL_S


def movement(ctx: RunContext, name: str, cfg: Fig12Config | None = None) -> dict[str, Any]:
    """Plan example ``name`` from the circle's middle and execute it in the world."""
    from anticipation.sensing.sectors import SectorSensor
    from anticipation.simulate.goal import FastAnnealing, plan_goal
    from anticipation.world.scene import Pose

    cfg = Fig12Config.for_scale(ctx.scale) if cfg is None else cfg
    sector, goal = EXAMPLES[name]
    scene = P.circle_scene()
    world = P.world(scene, seed=ctx.seed_for(ID, "world", name))
    sensor = SectorSensor(world.camera)
    start = world.reset(Pose(*P.circle_center(scene), scene.robot.heading))
    observed = [np.asarray(sensor.process(world.observe()), dtype=np.float64)]
    plan = plan_goal(
        P.model(ctx, cfg),
        observed[0],
        sector,
        goal,
        FastAnnealing(max_iter=cfg.anneal_max_iter),
        seed=ctx.seed_for(ID, "plan", name),
        max_links=cfg.goal_max_links,
        min_distance_px=P.too_close_px(),
    )
    path, contact = [(start.x, start.y, start.heading)], False
    for vl, vr in plan.commands:
        contact = bool(world.step(float(vl), float(vr), cfg.interval_s).contact) or contact
        path.append((world.pose.x, world.pose.y, world.pose.heading))
        observed.append(np.asarray(sensor.process(world.observe()), dtype=np.float64))
    xy = np.array(path)
    d, h = xy[-1, :2] - xy[0, :2], start.heading
    fwd, left = d[0] * np.cos(h) + d[1] * np.sin(h), -d[0] * np.sin(h) + d[1] * np.cos(h)
    turn = np.degrees(np.angle(np.exp(1j * (xy[-1, 2] - h))))
    initial, final = observed[0][sector], observed[-1][sector]
    return {
        "sector": sector,
        "goal_px": goal,
        "found": bool(plan.found),
        "n_links": int(plan.n_links),
        "commands": plan.commands,
        "predicted_px": plan.predicted[:, sector],
        "observed_px": np.array(observed)[:, sector],
        "initial_px": float(initial),
        "final_px": float(final),
        "closer": bool(abs(final - goal) < abs(final - initial)),
        "forward_m": float(fwd),
        "left_m": float(left),
        "heading_change_deg": float(turn),
        "bearing_deg": float(np.degrees(np.arctan2(left, fwd))),
        "contact": contact,
        "path": xy,
    }


def measure(ctx: RunContext, cfg: Fig12Config) -> dict[str, dict[str, Any]]:
    """Both examples, planned and executed (:func:`movement`)."""
    return {name: movement(ctx, name, cfg) for name in EXAMPLES}


def result(
    cfg: Fig12Config, measured: dict[str, dict[str, Any]], figures: list[Figure]
) -> ExperimentResult:
    """The two movement targets, the table and the result."""
    ex = measured
    a, b = ex["A"], ex["B"]
    keys = ("forward_m", "left_m", "bearing_deg", "heading_change_deg", "initial_px", "final_px")
    keys += ("closer",)
    lo, hi = BACK_RIGHT_DEG
    targets = [
        Target(
            f"A (sector 4, back right, to 50 px): moves backward and to the right (net "
            f"displacement's bearing in [{lo:g}°, {hi:g}°]) and ends closer to the goal than "
            "to its start value",
            {k: a[k] for k in keys},
            lo <= a["bearing_deg"] <= hi and a["closer"],
            paper="backward in a rightward curve",
        ),
        Target(
            f"B (front sector, to 50 px): moves forward with a heading change of at most "
            f"{STRAIGHT_DEG:g}° and ends closer to the goal than to its start value",
            {k: b[k] for k in keys},
            b["forward_m"] > 0 and abs(b["heading_change_deg"]) <= STRAIGHT_DEG and b["closer"],
            paper="straight toward the obstacles",
        ),
    ]
    table = [
        {
            "example": name,
            "goal": f"sector {e['sector']} → {e['goal_px']:g} px",
            "links": e["n_links"],
            "found in prediction": e["found"],
            "commands (mm/s)": "; ".join(f"({vl:.0f}, {vr:.0f})" for vl, vr in e["commands"]),
            "start / final value (px)": f"{e['initial_px']:.1f} / {e['final_px']:.1f}",
            "predicted final (px)": float(e["predicted_px"][-1]),
            "forward / left (m)": f"{e['forward_m']:+.3f} / {e['left_m']:+.3f}",
            "bearing of the displacement (°)": e["bearing_deg"],
            "heading change (°)": e["heading_change_deg"],
            "contact": e["contact"],
        }
        for name, e in ex.items()
    ]
    return ExperimentResult(
        id=ID,
        title="P2 Fig. 12: two goal-directed movements, back right (A) and front (B)",
        values={name: {k: v for k, v in e.items() if k != "path"} for name, e in ex.items()},
        paper={"A": "backward in a rightward curve", "B": "straight toward the obstacles"},
        targets=targets,
        figures=figures,
        tables={"examples": table},
        notes=P.scale_note(cfg)
        + " Both examples start in the middle of the circle; simulated annealing plans, the "
        "world executes (2 s per link, with its wheel-speed noise).",
    )


def figures(ctx: RunContext, cfg: Fig12Config, measured: dict[str, Any]) -> list[Figure]:
    """Left, the executed paths; right, the goal sector per link, predicted and measured."""
    ex = measured
    plt = P.pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.6))
    P.draw_circle(axes[0], P.circle_scene())
    for (name, e), color, ax in zip(ex.items(), ("tab:blue", "tab:orange"), axes[1:], strict=True):
        xy = e["path"]
        axes[0].plot(xy[:, 0], xy[:, 1], "o-", ms=3, color=color, label=name)
        for x, y, h in xy[[0, -1]]:
            axes[0].arrow(x, y, 0.12 * np.cos(h), 0.12 * np.sin(h), width=0.01, color=color)
        links = np.arange(len(e["observed_px"]))
        ax.plot(links, e["predicted_px"], "s--", color=color, label="predicted (chain)")
        ax.plot(links, e["observed_px"], "o-", color="k", label="measured (world)")
        ax.axhline(e["goal_px"], color="grey", ls=":", label="goal")
        ax.set_xticks(links)
        ax.set_xlabel("link")
        ax.set_ylabel(f"sector {e['sector']} (px)")
        ax.set_title(f"{name}: sector {e['sector']} → {e['goal_px']:g} px", fontsize=9)
        ax.legend(fontsize=7)
    axes[0].set_aspect("equal")
    axes[0].set_xlabel("x (m)")
    axes[0].set_ylabel("y (m)")
    axes[0].legend(fontsize=7)
    axes[0].set_title("executed paths (arrows: heading at start and end)", fontsize=9)
    fig.tight_layout()
    figure = Figure(
        ctx.save_figure(fig, "p2_fig12_examples.png", dpi=120),
        "P2 Fig. 12: A, the back-right sector brought to a low value (P2: backward in a "
        "rightward curve); B, the front sector (P2: straight toward the obstacles). Left: the "
        "executed paths from the middle of the circle; right: the goal sector per link, "
        "predicted by the chain and measured in the world.",
    )
    return [figure]


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring): measure, draw, judge."""
    cfg = Fig12Config.for_scale(ctx.scale)
    measured = measure(ctx, cfg)
    return result(cfg, measured, figures(ctx, cfg, measured))


EXPERIMENT = register(
    Experiment(
        id=ID, paper="p2", title="P2 Fig. 12: two goal-directed movements", run=run, stages=P.stages
    )
)
