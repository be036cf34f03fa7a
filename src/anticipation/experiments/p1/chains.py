"""Long mental simulations: what one step loses, how fast a mental turn turns, a full turn.

P1's judgments rest on chains of anticipation steps (about 265 steps for Fig. 13, thousands for
Fig. 16). This experiment measures a forward model's faithfulness where chains need it, against
the world's true images (evaluation only), from start poses drawn at random in the four
training arenas (clear enough to spin, close enough to see bricks; no wheel-speed noise, so the
truth is exactly the commanded movement):

* **one step, every exploration command**: from each true image, one forward step (no
  denoiser, and also with the q = 5 denoiser of run 0) under each command of P1's exploration
  set (§3.1); obstacles (blobs, :mod:`anticipation.sensing.obstacles`) of the true next image
  that have no partner in the prediction are *lost*;
* **mental turn rate**: chains of :data:`SPIN_STEPS` steps of each spin command of the set
  (v_L = −v_R), forward model then q = 5 denoiser, against the world's turn
  (:mod:`~anticipation.experiments.p1._ring_rotation`, median over starts);
* **a full turn on the spot**: :data:`FULL_TURN_STEPS` steps of (25, −25) mm/s (the world turns
  about 10.06° per step, so 36 steps are one turn), chained with the q = 5 denoiser: the share
  of the start image's obstacles that are back where they started (matched to the start image's
  blobs), and the obstacle-level curve against the world at every step;
* **an imagined avoidance run beside the world's**: P1 §4.2's avoidance rules simulated from a
  validation passage (:func:`~anticipation.world.validation.validation_deadends`, never a Fig. 11
  set-up), then the same commands executed in the world; a GIF shows both side by side.

Targets (issue 15): one step loses ≤ 2 % of the obstacles for every exploration command; the
mental turn rate is within 3 % of the world's for every spin command; after the full turn
≥ 90 % of the start image's obstacles are back where they started.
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
from anticipation.experiments.p1 import _pipeline as pipe
from anticipation.sensing.obstacles import THRESHOLD, blobs, match_blobs

ID = "p1.chains"
STARTS = {"tiny": 2, "quick": 6, "paper": 16}
SPIN_STEPS = 10
FULL_TURN = (25.0, -25.0)
FULL_TURN_STEPS = 36
LOST_TARGET = 0.02
RATE_TARGET = 0.03
BACK_TARGET = 0.9


def exploration_commands() -> np.ndarray:
    """P1 §3.1's moving commands (mm/s), (38, 2)."""
    from anticipation.explore.rules import p1_velocity_set

    v = np.asarray(p1_velocity_set(), dtype=np.float32)
    return v[np.abs(v).sum(axis=1) > 0]


def spin_commands() -> np.ndarray:
    """The exploration commands that turn on the spot (v_L = −v_R)."""
    v = exploration_commands()
    return v[v[:, 0] == -v[:, 1]]


def true_rollouts(ctx: RunContext, commands: np.ndarray, steps: int, tag: str) -> np.ndarray:
    """The world's images (S, C, steps + 1, 40, 40): each command held from each start pose.

    Start poses are drawn in the training arenas (seeded by ``tag``); a pose is used only if
    every command's run is contact-free and its first image shows an obstacle.
    """
    from anticipation.sensing.retina import Retina
    from anticipation.world.pioneer import PioneerWorld
    from anticipation.world.scene import load_scene, shipped_scene_paths
    from anticipation.world.validation import spin_start_poses

    n_starts = STARTS[ctx.scale]
    cmds = np.asarray(commands, dtype=np.float32)

    def build(tmp):
        rng = np.random.default_rng(ctx.seed_for(ID, tag, "starts"))
        paths = shipped_scene_paths("p1-train")
        out = []
        for i in range(n_starts):
            scene = load_scene(paths[i % len(paths)])
            world = PioneerWorld(scene, seed=ctx.seed_for(ID, tag, i), speed_noise_mm_s=0.0)
            retina = Retina(world.camera)
            for pose in spin_start_poses(scene, rng, 50):
                runs = []
                for c in cmds:
                    world.reset(pose)
                    frames = [retina.process(world.observe())]
                    for _ in range(steps):
                        if world.step(*c).contact:
                            break
                        frames.append(retina.process(world.observe()))
                    if len(frames) < steps + 1:
                        break
                    runs.append(np.stack(frames))
                if len(runs) == len(cmds) and (runs[0][0] >= THRESHOLD).sum() > 4:
                    out.append(np.stack(runs))
                    break
        np.save(tmp / "truth.npy", np.stack(out).astype(np.float32))

    params = {"n": n_starts, "commands": cmds.tolist(), "steps": steps, "tag": tag}
    art = ctx.artifact("p1-chains-truth", params, build)
    return np.load(art / "truth.npy")


def lost_share(pred: np.ndarray, truth: np.ndarray) -> tuple[int, int]:
    """``(lost, true)`` obstacle counts of predictions against true images (both (N, 40, 40))."""
    lost = total = 0
    for p, t in zip(pred, truth, strict=True):
        m = match_blobs(blobs(p), blobs(t))
        lost += m["vanished"]
        total += m["true"]
    return lost, total


def _one_step(ctx: RunContext, sims: dict[str, Any]) -> dict[str, Any]:
    cmds = exploration_commands()
    if ctx.scale == "tiny":  # the smoke test's budget: every eighth command
        cmds = cmds[::8]
    truth = true_rollouts(ctx, cmds, 1, "one-step")  # (S, C, 2, 40, 40)
    rows, worst = [], {k: 0.0 for k in sims}
    pooled = {k: [0, 0] for k in sims}
    for j, c in enumerate(cmds):
        row: dict[str, Any] = {"command": [float(c[0]), float(c[1])]}
        for name, sim in sims.items():
            pred = sim.step(truth[:, j, 0], c).numpy()
            lost, total = lost_share(pred, truth[:, j, 1])
            row[name] = lost / max(total, 1)
            pooled[name][0] += lost
            pooled[name][1] += total
            worst[name] = max(worst[name], row[name])
        rows.append(row)
    return {
        "rows": rows,
        "worst": worst,
        "pooled": {k: v[0] / max(v[1], 1) for k, v in pooled.items()},
    }


def _turn_rates(ctx: RunContext, sim: Any) -> dict[str, Any]:
    from anticipation.experiments.p1._ring_rotation import step_rotations

    spins = spin_commands()
    truth = true_rollouts(ctx, spins, SPIN_STEPS, "spins")
    out = []
    for j, c in enumerate(spins):
        mental = sim.rollout(truth[:, j, 0], np.tile(c, (SPIN_STEPS, 1))).numpy()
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


def _full_turn(ctx: RunContext, sim: Any) -> dict[str, Any]:
    truth = true_rollouts(ctx, np.array([FULL_TURN]), FULL_TURN_STEPS, "full-turn")[:, 0]
    mental = sim.rollout(truth[:, 0], np.tile(FULL_TURN, (FULL_TURN_STEPS, 1))).numpy()
    back = [match_blobs(blobs(m[-1]), blobs(t[0])) for m, t in zip(mental, truth, strict=True)]
    n_true = sum(b["true"] for b in back)
    curve = []
    for t in range(FULL_TURN_STEPS + 1):
        lost, total = lost_share(mental[:, t], truth[:, t])
        curve.append(lost / max(total, 1))
    return {
        "back_share": sum(b["matched"] for b in back) / max(n_true, 1),
        "start_obstacles": n_true,
        "lost_vs_world_per_step": curve,
        "mental": mental,
        "truth": truth,
    }


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring)."""
    from anticipation.experiments.p1 import _chain_figures as figs
    from anticipation.experiments.p1._judgments import TrainingRun, load_run

    # training run 0 only (forward model 0, q = 5 denoiser 0): nothing else is built
    fwd, s2 = str(pipe.p1_forward(ctx, 0)), pipe.prediction_noise(ctx, 0)
    chain = load_run(TrainingRun("F1D1", fwd, str(pipe.p1_denoiser(ctx, 0, q=5)), s2))
    raw = load_run(TrainingRun("F1", fwd, None))
    one = _one_step(ctx, {"forward model": raw, "forward + q=5 denoiser": chain})
    rates = _turn_rates(ctx, chain)
    turn = _full_turn(ctx, chain)
    run_pair = figs.avoidance_beside_world(ctx, chain)
    figures = [
        Figure(
            figs.one_step_figure(ctx, one),
            "One forward step from the true images under "
            "every exploration command: share of the true obstacles lost (forward model "
            "alone, and with the q = 5 denoiser after it).",
        ),
        Figure(
            figs.full_turn_figure(ctx, turn),
            f"A full mental turn on the spot "
            f"({FULL_TURN_STEPS} steps of (25, -25) mm/s, forward model + q = 5 denoiser), "
            "beside the world's images; right: share of true obstacles lost per step.",
        ),
        Figure(
            run_pair["gif"],
            "An imagined obstacle-avoidance run (P1 §4.2, validation "
            "passage) beside the world's true images under the same commands.",
        ),
    ]
    model = pipe.forward_name(ctx)
    targets = [
        Target(
            f"one forward step from the true images loses ≤ {LOST_TARGET:.0%} of the obstacles "
            "for every exploration command (worst command)",
            one["worst"]["forward model"],
            one["worst"]["forward model"] <= LOST_TARGET,
            caveat="training run 0 only (one forward model, one denoiser)",
        ),
        Target(
            f"mental turn rate (forward + q=5 denoiser, {SPIN_STEPS} steps) within "
            f"{RATE_TARGET:.0%} of the world's for every spin command (worst relative error)",
            rates["worst"],
            rates["worst"] <= RATE_TARGET,
            caveat="training run 0 only (one forward model, one denoiser)",
        ),
        Target(
            f"after a full mental turn ({FULL_TURN_STEPS} steps of (25, -25)) ≥ "
            f"{BACK_TARGET:.0%} of the start image's obstacles are back where they started",
            turn["back_share"],
            turn["back_share"] >= BACK_TARGET,
            caveat="training run 0 only (one forward model, one denoiser)",
        ),
    ]
    return ExperimentResult(
        id=ID,
        title="P1 chains: one step per command, mental turn rate, a full turn",
        values={
            "forward_model": model,
            "one_step_lost": one,
            "turn_rates": rates,
            "full_turn": {k: v for k, v in turn.items() if k not in ("mental", "truth")},
            "avoidance_beside_world": run_pair["values"],
        },
        targets=targets,
        figures=figures,
        tables={
            "one step lost share per command": one["rows"],
            "mental turn rate per spin command": rates["rows"],
        },
    )


EXPERIMENT = register(
    Experiment(
        id=ID,
        paper="p1",
        title="P1 chains: one step per command, mental turn rate, a full turn",
        run=run,
    )
)
