"""Long mental simulations: what one step loses, how fast a mental turn turns, a full turn.

P1's judgments rest on chains of anticipation steps (about 265 steps for Fig. 13, thousands for
Fig. 16). This experiment measures a forward model's faithfulness where chains need it, against
the world's true images (evaluation only), from start poses drawn at random in the four
training arenas (:mod:`~anticipation.experiments.p1._truth`: clear enough to spin, close enough
to see bricks; no wheel-speed noise, so the truth is exactly the commanded movement):

* **one step, every exploration command**: from each true image, one forward step (no
  denoiser, and also with the q = 5 denoiser of run 0) under each command of P1's exploration
  set (§3.1); obstacles (blobs, :mod:`anticipation.sensing.obstacles`) of the true next image
  that have no partner in the prediction are *lost*;
* **mental turn rate**: chains of ``spin_steps`` (10) steps of each spin command of the set
  (v_L = −v_R), forward model then q = 5 denoiser, against the world's turn
  (:mod:`~anticipation.experiments.p1._ring_rotation`, median over starts);
* **a full turn on the spot**: ``full_turn_steps`` (36) steps of (25, −25) mm/s (the world
  turns about 10° per step, so 36 steps are one turn), chained with the q = 5 denoiser: the
  share of the start image's obstacles that are back where they started (matched to the start
  image's blobs), and the obstacle-level curve against the world at every step;
* **an imagined avoidance run beside the world's**: P1 §4.2's avoidance rules simulated from a
  validation passage (:func:`~anticipation.world.validation.validation_deadends`, never a Fig. 11
  set-up), then the same commands executed in the world; a GIF shows both side by side.

Targets (issue 15): one step loses ≤ 2 % of the obstacles for every exploration command; the
mental turn rate is within 3 % of the world's for every spin command; after the full turn
≥ 90 % of the start image's obstacles are back where they started.

Beside the targets (which count every obstacle and stay the checks), the same shares are
reported for the obstacles a predictor of the image can know: in one step, the true
obstacles whose floor point the start image showed (``... (in view)``; the others enter the
view across the image's border with the movement, ``entering_share``); in the full turn, the
start obstacles within the largest circle about the robot's centre that the image holds
(``back_share_in_view``; an obstacle beyond it leaves the square image for part of the turn).
Both use the true camera geometry and serve the evaluation only.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

from anticipation.experiments.base import (
    Experiment,
    ExperimentResult,
    Figure,
    RunContext,
    Target,
    register,
)
from anticipation.experiments.p1 import _pipeline as pipe
from anticipation.experiments.p1 import _stages as S
from anticipation.experiments.p1._config import P1Config

ID = "p1.chains"
CAVEAT = "training run 0 only (one forward model, one denoiser)"


@dataclasses.dataclass(frozen=True)
class ChainsConfig(P1Config):
    """Sizes and protocol of ``p1.chains``.

    Attributes:
        starts: start poses in the training arenas (tiny 2, quick 6, paper 16).
        command_stride: every how many-th exploration command the one-step test uses (tiny
            scale: every eighth, the smoke test's budget; else all).
        spin_steps: steps of each spin command for the mental turn rate.
        full_turn: the full turn's wheel speeds (v_L, v_R), mm/s.
        full_turn_steps: steps of the full turn.
        avoidance_steps: step cap of the imagined avoidance run.
        lost_target: most share of obstacles one step may lose (worst command).
        rate_target: most relative error of the mental turn rate (worst spin command).
        back_target: least share of the start image's obstacles back after the full turn.
    """

    starts: int = 6
    command_stride: int = 1
    spin_steps: int = 10
    full_turn: tuple[float, float] = (25.0, -25.0)
    full_turn_steps: int = 36
    avoidance_steps: int = 60
    lost_target: float = 0.02
    rate_target: float = 0.03
    back_target: float = 0.9

    PER_SCALE = {
        "tiny": {"starts": 2, "command_stride": 8},
        "quick": {"starts": 6},
        "paper": {"starts": 16},
    }


def measure(ctx: RunContext, cfg: ChainsConfig) -> dict[str, Any]:
    """The four measurements of the module docstring, with training run 0's models."""
    from anticipation.experiments.p1 import _chain_measures as M
    from anticipation.experiments.p1._judgments import TrainingRun, load_run

    # training run 0 only (forward model 0, q = 5 denoiser 0): nothing else is built
    fwd, s2 = str(pipe.p1_forward(ctx, 0)), pipe.prediction_noise(ctx, 0)
    chain = load_run(TrainingRun("F1D1", fwd, str(pipe.p1_denoiser(ctx, 0, q=5)), s2))
    raw = load_run(TrainingRun("F1", fwd, None))
    sims = {"forward model": raw, "forward + q=5 denoiser": chain}
    return {
        "forward_model": pipe.forward_name(ctx),
        "one_step_lost": M.one_step(ctx, cfg.starts, cfg.command_stride, sims),
        "turn_rates": M.turn_rates(ctx, cfg.starts, cfg.spin_steps, chain),
        "full_turn": M.full_turn(ctx, cfg.starts, cfg.full_turn, cfg.full_turn_steps, chain),
        "avoidance_beside_world": M.avoidance_beside_world(ctx, chain, cfg.avoidance_steps),
        "mass_budget": M.mass_budgets(raw.forward),
    }


def figures(ctx: RunContext, cfg: ChainsConfig, measured: dict[str, Any]) -> list[Figure]:
    """One-step losses per command, the full turn beside the world, the avoidance GIF."""
    from anticipation.experiments.p1 import _chain_figures as figs

    out = [
        Figure(
            figs.one_step_figure(ctx, measured["one_step_lost"], cfg.lost_target),
            "One forward step from the true images under "
            "every exploration command: share of the true obstacles lost (forward model "
            "alone, and with the q = 5 denoiser after it).",
        ),
        Figure(
            figs.full_turn_figure(ctx, measured["full_turn"]),
            f"A full mental turn on the spot "
            f"({cfg.full_turn_steps} steps of (25, -25) mm/s, forward model + q = 5 denoiser), "
            "beside the world's images; right: share of true obstacles lost per step.",
        ),
        Figure(
            figs.avoidance_gif(ctx, measured["avoidance_beside_world"]),
            "An imagined obstacle-avoidance run (P1 §4.2, validation "
            "passage) beside the world's true images under the same commands.",
        ),
    ]
    if measured["mass_budget"] is not None:
        out.append(
            Figure(
                figs.mass_budget_figure(ctx, measured["mass_budget"]),
                "The transport model's mass budget under (25, -25) mm/s: the total weight "
                "each source pixel sends to the next image (1 = its content passed on once); "
                "right: its distribution per spin command.",
            )
        )
    return out


def result(cfg: ChainsConfig, measured: dict[str, Any], figures: list[Figure]) -> ExperimentResult:
    """The three targets of the module docstring and the result."""
    one, rates, turn = measured["one_step_lost"], measured["turn_rates"], measured["full_turn"]
    mass = measured["mass_budget"]
    worst_one = one["worst"]["forward model"]
    targets = [
        Target(
            f"one forward step from the true images loses ≤ {cfg.lost_target:.0%} of the "
            "obstacles for every exploration command (worst command)",
            worst_one,
            worst_one <= cfg.lost_target,
            caveat=CAVEAT,
        ),
        Target(
            f"mental turn rate (forward + q=5 denoiser, {cfg.spin_steps} steps) within "
            f"{cfg.rate_target:.0%} of the world's for every spin command (worst relative error)",
            rates["worst"],
            rates["worst"] <= cfg.rate_target,
            caveat=CAVEAT,
        ),
        Target(
            f"after a full mental turn ({cfg.full_turn_steps} steps of (25, -25)) ≥ "
            f"{cfg.back_target:.0%} of the start image's obstacles are back where they started",
            turn["back_share"],
            turn["back_share"] >= cfg.back_target,
            caveat=CAVEAT,
        ),
    ]
    return ExperimentResult(
        id=ID,
        title="P1 chains: one step per command, mental turn rate, a full turn",
        values={
            "forward_model": measured["forward_model"],
            "one_step_lost": one,
            "turn_rates": rates,
            "one_step_lost_in_view_worst": one["worst"]["forward model (in view)"],
            "one_step_entering_share": one["entering_share"],
            "full_turn": {k: v for k, v in turn.items() if k not in ("mental", "truth")},
            "avoidance_beside_world": measured["avoidance_beside_world"]["values"],
            "mass_budget_outside_band_spin": (
                None if mass is None else round(mass["outside_spin"], 4)
            ),
        },
        targets=targets,
        figures=figures,
        tables={
            "one step lost share per command": one["rows"],
            "mental turn rate per spin command": rates["rows"],
        }
        | ({} if mass is None else {"mass budget per command": mass["rows"]}),
    )


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring)."""
    cfg = ChainsConfig.for_scale(ctx.scale)
    measured = measure(ctx, cfg)
    return result(cfg, measured, figures(ctx, cfg, measured))


EXPERIMENT = register(
    Experiment(
        id=ID,
        paper="p1",
        title="P1 chains: one step per command, mental turn rate, a full turn",
        run=run,
        stages=functools.partial(S.training_stages, forward_runs=1, denoiser_runs=1),
    )
)
