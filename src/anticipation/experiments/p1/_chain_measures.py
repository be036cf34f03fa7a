"""The measurements of ``p1.chains``: one step per command, turn rates, a full turn, avoidance.

Each function measures one item of :mod:`~anticipation.experiments.p1.chains`' protocol against
the world's true images (evaluation only): :func:`one_step`, :func:`turn_rates`,
:func:`full_turn` from start poses in the training arenas (:func:`true_rollouts`), and
:func:`avoidance_beside_world` from a validation passage.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from anticipation.experiments.base import RunContext
from anticipation.experiments.p1._in_view import back_counts, lost_in_view
from anticipation.sensing.obstacles import lost_share

ID = "p1.chains"
VALIDATION_PASSAGE = "validation-deadend-corridor-1"
"""The validation set-up whose imagined avoidance run is shown beside the world's."""


def exploration_commands() -> np.ndarray:
    """P1 §3.1's moving commands (mm/s), (38, 2)."""
    from anticipation.explore.rules import p1_velocity_set

    v = np.asarray(p1_velocity_set(), dtype=np.float32)
    return v[np.abs(v).sum(axis=1) > 0]


def spin_commands() -> np.ndarray:
    """The exploration commands that turn on the spot (v_L = −v_R)."""
    v = exploration_commands()
    return v[v[:, 0] == -v[:, 1]]


def true_rollouts(
    ctx: RunContext, starts: int, commands: np.ndarray, steps: int, tag: str
) -> np.ndarray:
    """The world's images (S, C, steps + 1, 40, 40): each command held from each start pose.

    ``starts`` start poses are drawn in the training arenas (seeded by ``tag``;
    :func:`~anticipation.experiments.p1._truth.arena_rollouts`).
    """
    from anticipation.experiments.p1._truth import arena_rollouts

    cmds = np.asarray(commands, dtype=np.float32)

    def build(tmp):
        rng = np.random.default_rng(ctx.seed_for(ID, tag, "starts"))
        seeds = [ctx.seed_for(ID, tag, i) for i in range(starts)]
        np.save(tmp / "truth.npy", arena_rollouts(rng, seeds, cmds, steps)[0])

    params = {"n": starts, "commands": cmds.tolist(), "steps": steps, "tag": tag}
    return np.load(ctx.artifact("p1-chains-truth", params, build) / "truth.npy")


def one_step(ctx: RunContext, starts: int, stride: int, sims: dict[str, Any]) -> dict[str, Any]:
    """One step from the true images under every ``stride``-th exploration command.

    Besides every true obstacle, the obstacles *in view* are counted apart: those whose
    floor point the start image showed (:meth:`FlatWorldEgoMotion.source_in_view`, the true
    geometry, evaluation only). The others enter the view with the movement, beyond the
    image's border, and no predictor that sees only the start image can know them.

    Returns:
        ``rows`` (per command, the lost share of each simulator in ``sims``, and of the
        obstacles in view, ``<name> (in view)``), ``worst`` and ``pooled`` (over all
        commands) per simulator and per ``<name> (in view)``, and ``entering_share`` (true
        obstacles that entered the view, pooled).
    """
    from anticipation.experiments.p1._ego_motion import FlatWorldEgoMotion

    cmds = exploration_commands()[::stride]
    truth = true_rollouts(ctx, starts, cmds, 1, "one-step")  # (S, C, 2, 40, 40)
    ego = FlatWorldEgoMotion()
    keys = [k for name in sims for k in (name, f"{name} (in view)")]
    rows, worst = [], {k: 0.0 for k in keys}
    pooled = {k: [0, 0] for k in keys}
    for j, c in enumerate(cmds):
        row: dict[str, Any] = {"command": [float(c[0]), float(c[1])]}
        view = ego.source_in_view(float(c[0]), float(c[1]))
        for name, sim in sims.items():
            pred = sim.step(truth[:, j, 0], c).numpy()
            counts = lost_in_view(pred, truth[:, j, 1], view)
            for key, (lost, total) in zip((name, f"{name} (in view)"), counts, strict=True):
                row[key] = lost / max(total, 1)
                pooled[key][0] += lost
                pooled[key][1] += total
                worst[key] = max(worst[key], row[key])
        rows.append(row)
    first = next(iter(sims))
    n_all, n_view = pooled[first][1], pooled[f"{first} (in view)"][1]
    return {
        "rows": rows,
        "worst": worst,
        "pooled": {k: v[0] / max(v[1], 1) for k, v in pooled.items()},
        "entering_share": 1 - n_view / max(n_all, 1),
    }


def turn_rates(ctx: RunContext, starts: int, n: int, sim: Any) -> dict[str, Any]:
    """Mental against world turn rate of ``n``-step chains of every spin command.

    Returns:
        ``rows`` (per command: world and mental degrees per step, relative error) and
        ``worst`` (the largest relative error).
    """
    from anticipation.experiments.p1._ring_rotation import step_rotations

    spins = spin_commands()
    truth = true_rollouts(ctx, starts, spins, n, "spins")
    out = []
    for j, c in enumerate(spins):
        mental = sim.rollout(truth[:, j, 0], np.tile(c, (n, 1))).numpy()
        world = float(np.median(step_rotations(truth[:, j]).mean(axis=1)))
        mind = float(np.median(step_rotations(mental).mean(axis=1)))
        out.append(
            {
                "command": [float(c[0]), float(c[1])],
                "world_deg": world,
                "mental_deg": mind,
                "relative_error": abs(mind - world) / max(abs(world), 1e-9),
            }
        )
    return {"rows": out, "worst": max(r["relative_error"] for r in out)}


def full_turn(ctx: RunContext, starts: int, turn: tuple[float, float], n: int, sim: Any) -> dict:
    """``n`` chained steps of ``turn`` from the true start images against the world's.

    Returns:
        ``back_share`` (start obstacles matched by the last mental image), ``start_obstacles``,
        ``back_share_in_view`` and ``start_obstacles_in_view`` (the same for the start
        obstacles within :func:`turn_radius_in_view`, which stay in the image all turn long),
        ``lost_vs_world_per_step``, and the images ``mental`` and ``truth`` (S, n + 1, 40, 40).
    """
    truth = true_rollouts(ctx, starts, np.array([turn]), n, "full-turn")[:, 0]
    mental = sim.rollout(truth[:, 0], np.tile(turn, (n, 1))).numpy()
    back = back_counts(mental[:, -1], truth[:, 0])
    curve = []
    for t in range(n + 1):
        lost, total = lost_share(mental[:, t], truth[:, t])
        curve.append(lost / max(total, 1))
    return {
        "back_share": back["back"] / max(back["start"], 1),
        "start_obstacles": back["start"],
        "back_share_in_view": back["back_in_view"] / max(back["start_in_view"], 1),
        "start_obstacles_in_view": back["start_in_view"],
        "in_view_radius_px": back["radius_px"],
        "lost_vs_world_per_step": curve,
        "mental": mental,
        "truth": truth,
    }


def avoidance_beside_world(ctx: RunContext, sim: Any, max_steps: int = 60) -> dict[str, Any]:
    """Simulate P1 §4.2's avoidance from a validation passage, then drive it in the world.

    Returns:
        ``values``: the mental verdict and steps, the world's steps without contact and per
        step the share of the world's obstacles the mental image lost; ``mental`` and ``true``:
        the two image sequences (the world's up to its first contact); ``center``: the retina's
        robot centre.
    """
    from anticipation.sensing.retina import Retina
    from anticipation.simulate.plans import AvoidancePlan, retina_sectors
    from anticipation.world.pioneer import PioneerWorld
    from anticipation.world.validation import validation_deadends

    scene = next(s for s in validation_deadends() if s.name == VALIDATION_PASSAGE)
    world = PioneerWorld(scene, seed=ctx.seed_for(ID, "avoidance"), speed_noise_mm_s=0.0)
    retina = Retina(world.camera)
    start = retina.process(world.observe())
    sectors = retina_sectors(center=retina.robot_center)
    res = AvoidancePlan(max_steps=max_steps).run(sim, start[None], sectors, keep=True)
    mental, cmds = res.images[0], res.commands[0]
    true = [start]
    for c in cmds:
        if world.step(*c).contact:
            break
        true.append(retina.process(world.observe()))
    true = np.stack(true)
    n = len(true)
    lost = [lost_share(mental[t : t + 1], true[t : t + 1]) for t in range(n)]
    return {
        "values": {
            "scene": scene.name,
            "verdict": res.verdicts[0],
            "steps": int(res.steps[0]),
            "world_steps_without_contact": n - 1,
            "lost_share_per_step": [a / max(b, 1) for a, b in lost],
        },
        "mental": mental,
        "true": true,
        "center": retina.robot_center,
    }


MASS_BAND = (0.5, 1.5)
"""A source pixel whose mass budget lies outside this band loses (or doubles) at least half of
its content in one step (:func:`mass_budgets`)."""


def mass_budgets(forward: Any) -> dict[str, Any] | None:
    """Per exploration command, how evenly a transport model's step passes content on.

    The *mass budget* of a source pixel is the total weight it sends to the next image
    (:meth:`~anticipation.models.transport.TransportForwardModel.mass_budget`): 1 everywhere
    for a lossless rotation on the spot; below 1 the pixel's content fades, above 1 it is
    copied into more pixels than it covers. A diagnostic of *why* obstacles are lost per step
    (no target). ``None`` for forward models without transport weights (Eq. 1).

    Returns:
        ``rows`` (per command: percentiles 10/50/90 and the share of active pixels outside
        :data:`MASS_BAND`), ``outside_spin`` (that share pooled over the spin commands),
        ``map_command`` and ``map`` (the (40, 40) budget of the (25, −25) turn, for the figure).
    """
    if not hasattr(forward, "mass_budget"):
        return None
    rows, spin_out = [], []
    lo, hi = MASS_BAND
    for cmd in exploration_commands():
        b = forward.mass_budget(cmd)
        b = b[np.isfinite(b)]
        out = float(np.mean((b < lo) | (b > hi)))
        p10, p50, p90 = np.percentile(b, [10, 50, 90])
        rows.append(
            {
                "command": [float(cmd[0]), float(cmd[1])],
                "p10": round(float(p10), 3),
                "median": round(float(p50), 3),
                "p90": round(float(p90), 3),
                "outside_band": round(out, 4),
            }
        )
        if cmd[0] == -cmd[1]:
            spin_out.append(out)
    turn = np.array([25.0, -25.0], np.float32)
    return {
        "rows": rows,
        "outside_spin": float(np.mean(spin_out)),
        "map_command": turn.tolist(),
        "map": forward.mass_budget(turn),
    }
