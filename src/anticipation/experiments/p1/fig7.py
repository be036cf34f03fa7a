"""P1 Fig. 7: a simulated turn with and without denoising, against the world's true images.

From start poses in the four training arenas (random clear poses, seeded;
:mod:`~anticipation.experiments.p1._truth`), the robot's true images under 20 intervals of the
turn (v_L, v_R) = (25, −25) mm/s are rendered by the simulated world (no wheel-speed noise, so
the truth is exactly the commanded movement). From the first true image only, the anticipator of
training run 0 simulates the same 20 steps raw (forward model only) and with the patch denoiser
for q = 0, 1, 5 and 20 (denoiser run 0 for each q).

Errors to the truth at each step:

* **pixel level**: mean squared error over the image; "image unchanged" (the start image kept)
  is the baseline;
* **obstacle level** (:mod:`anticipation.sensing.obstacles`): obstacles are the 8-connected
  blobs of pixels ≥ 0.5 with at least ``MIN_BLOB_PX`` pixels; predicted and true blobs are
  matched one-to-one by centroid (Hungarian assignment, gate ``GATE_PX``); a true blob without
  a partner has *vanished* (faded, or merged into a neighbour), a predicted blob without one is
  *spurious*; matched pairs give the centroid error.

The denoisers choose their units with the forward model's prediction noise s² measured on the
held-out exploration intervals (``PatchDenoiser.prediction_noise``); the q = 5 rollout with
P1's choice taken literally (s² = 0) is shown beside it as ``q=5, s²=0``.

Diagnostics (no targets): ``one_step_vanished_rate``, the same score for one forward step from
every *true* image (no chaining, no denoiser); ``q5_vanished_rate_in_view``, the target's share
over the true obstacles that stay in the image all turn long (``_in_view``; the others pass
through the part of the turn the square image does not show); ``per_step_vanished_rate``, that
step followed by the q = 5 denoiser, and the denoiser alone on the true images;
``vanished_by_blob_size`` and ``vanished_kinds`` (faded or merged), ``q5_faded_where`` (lost in
the forward step or erased by the denoiser); and ``rotation_deg``, how fast the world, one
forward step and the rollouts turn (``_ring_rotation.turn_rates``). Measured values and what
they showed: ``docs/results/p1.md``.

Targets (issue 4): with q = 5 the denoised rollout is closer to the truth at step 20 than the raw
one and than "image unchanged"; over 20 steps at most one true obstacle in ten vanishes or
merges, also checked for ``q=5 gated`` (the denoiser's novelty gate, beyond P1).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import numpy as np

from anticipation.errors import ConfigError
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
from anticipation.experiments.p1._fig7_diagnostics import (
    DIAGNOSTICS,
    P1_LITERAL,
    describe,
    diagnose,
)
from anticipation.experiments.p1._in_view import vanished_in_turn_view
from anticipation.experiments.p1._runs import novelty_quantile
from anticipation.sensing.obstacles import obstacle_curve, vanished_rate

TITLE = "P1 Fig. 7: rollout of a turn raw vs denoised, pixel and obstacle errors"
ID = "p1.fig7"
GATED = "q=5 gated"  # the rollout with the novelty-gated q = 5 denoiser (beyond P1)
CAVEAT = "training run 0 only (one forward model, one denoiser)"
VALUES = (
    "n_starts",
    "pixel_mse",
    "obstacle",
    "q5_vanished_rate",
    "q5_vanished_rate_in_view",
    "q5_gated_vanished_rate",
    "q5_gated_vanished_rate_in_view",
    "prediction_noise",
    *DIAGNOSTICS,
)
"""The measured quantities reported as the result's values, in the report's order."""


@dataclasses.dataclass(frozen=True)
class Fig7Config(P1Config):
    """Sizes and protocol of P1 Fig. 7.

    Attributes:
        starts: start poses in the training arenas (tiny 2, quick 8, paper 16).
        turn: the turn's wheel speeds (v_L, v_R), mm/s.
        steps: prediction steps of every rollout.
        qs: the denoisers' principal components (5 must be among them: the targets' q).
        vanish_target: most share of true obstacles that may vanish or merge over the steps.
    """

    starts: int = 8
    turn: tuple[float, float] = (25.0, -25.0)
    steps: int = 20
    qs: tuple[int, ...] = (0, 1, 5, 20)
    vanish_target: float = 0.1

    PER_SCALE = {"tiny": {"starts": 2}, "quick": {"starts": 8}, "paper": {"starts": 16}}

    def __post_init__(self) -> None:
        if 5 not in self.qs:
            raise ConfigError(f"Fig7Config.qs {self.qs}: must contain 5 (the targets' q)")
        if self.steps < 10:
            raise ConfigError(
                f"Fig7Config.steps {self.steps}: allowed >= 10 (the table reports step 10)"
            )


def true_turns(ctx: RunContext, cfg: Fig7Config) -> np.ndarray:
    """The world's images (S, steps + 1, 40, 40) of the turn from ``cfg.starts`` start poses."""
    from anticipation.experiments.p1._truth import arena_rollouts

    def build(tmp):
        rng = np.random.default_rng(ctx.seed_for(ID, "starts"))
        seeds = [ctx.seed_for(ID, "world", i) for i in range(cfg.starts)]
        truth, _ = arena_rollouts(rng, seeds, [cfg.turn], cfg.steps)
        np.save(tmp / "truth.npy", truth[:, 0])

    params = {"n": cfg.starts, "turn": cfg.turn, "steps": cfg.steps}
    return np.load(ctx.artifact("p1-fig7-truth", params, build) / "truth.npy")


def measure(ctx: RunContext, cfg: Fig7Config) -> dict[str, Any]:
    """Simulate the turn raw and denoised from the true start images and score it.

    Returns:
        ``truth`` and ``sims`` (rollout name -> (S, steps + 1, 40, 40)) for the figures, and
        the values of the module docstring: ``pixel_mse``, ``obstacle`` (per rollout),
        ``q5_vanished_rate``, ``prediction_noise`` and the diagnostics.
    """
    from anticipation.denoise.patches import PatchDenoiser
    from anticipation.models.registry import load_forward_model
    from anticipation.simulate.rollout import Anticipator

    truth = true_turns(ctx, cfg)
    fwd = load_forward_model(pipe.p1_forward(ctx, run=0))
    steps = cfg.steps
    cmds = np.tile(np.array(cfg.turn, np.float32), (steps, 1))
    start = truth[:, 0]
    s2 = pipe.prediction_noise(ctx, run=0)
    sims: dict[str, np.ndarray] = {"raw": Anticipator(fwd).rollout(start, cmds).numpy()}
    for q in cfg.qs:
        den = PatchDenoiser.load(pipe.p1_denoiser(ctx, run=0, q=q))
        sims[f"q={q}"] = Anticipator(fwd, den, prediction_noise=s2).rollout(start, cmds).numpy()
        if q == 5:  # P1's Algorithm 1 literally: line 6 as if the prediction were clean
            literal = Anticipator(fwd, den, prediction_noise=0.0)
            sims[P1_LITERAL] = literal.rollout(start, cmds).numpy()
            den5 = den  # for the per-step diagnostics below
    gate = novelty_quantile(ctx)  # beside P1's rollouts: the novelty-gated denoiser
    gated = PatchDenoiser.load(pipe.p1_denoiser(ctx, run=0, q=5)).set_novelty_gate(gate)
    sims[GATED] = Anticipator(fwd, gated, prediction_noise=s2).rollout(start, cmds).numpy()
    sims["unchanged"] = np.repeat(start[:, None], steps + 1, axis=1)
    pixel = {k: ((v - truth) ** 2).mean(axis=(0, 2, 3)).tolist() for k, v in sims.items()}
    obstacle = {k: obstacle_curve(v, truth) for k, v in sims.items()}
    q5 = "q=5"
    diagnostics = diagnose(fwd, den5, s2, truth, sims, cmds)
    return {
        "truth": truth,
        "sims": sims,
        "n_starts": int(truth.shape[0]),
        "pixel_mse": pixel,
        "obstacle": obstacle,
        "q5_vanished_rate": vanished_rate(obstacle[q5]),
        "q5_vanished_rate_in_view": vanished_in_turn_view(sims[q5], truth),
        "q5_gated_vanished_rate": vanished_rate(obstacle[GATED]),
        "q5_gated_vanished_rate_in_view": vanished_in_turn_view(sims[GATED], truth),
        "prediction_noise": s2,
        **diagnostics,
    }


def figures(ctx: RunContext, cfg: Fig7Config, measured: dict[str, Any]) -> list[Figure]:
    """The strip of mental images, its animation and the error curves."""
    from anticipation.experiments.p1._fig7_figures import draw

    return draw(ctx, cfg.steps, measured)


def result(cfg: Fig7Config, measured: dict[str, Any], figures: list[Figure]) -> ExperimentResult:
    """The targets and the result of the measured rollouts (module docstring)."""
    steps, q5 = cfg.steps, "q=5"
    pixel, obstacle = measured["pixel_mse"], measured["obstacle"]
    vanish_rate = measured["q5_vanished_rate"]
    table = []
    for k, o in obstacle.items():
        table.append(
            {
                "rollout": k,
                "pixel MSE step 1": pixel[k][1],
                "pixel MSE step 10": pixel[k][10],
                "pixel MSE step 20": pixel[k][steps],
                "vanished/merged over 20 steps": o["vanished_total"] / max(o["true_total"], 1),
                "spurious per true (step 20)": o["spurious_per_true"][steps],
                "centroid error px (step 20)": o["centroid_err_px"][steps],
                "blobs true/pred (step 20)": f"{o['count_true'][steps]:.0f}/"
                f"{o['count_pred'][steps]:.0f}",
            }
        )
    closer = pixel[q5][steps] < pixel["raw"][steps] and pixel[q5][steps] < pixel["unchanged"][steps]
    return ExperimentResult(
        id=ID,
        title="P1 Fig. 7: a simulated turn (25, −25) raw and denoised vs the world",
        values={k: measured[k] for k in VALUES},
        targets=[
            Target(
                "q = 5: pixel MSE at step 20 below the raw rollout's and below 'image unchanged'",
                {k: pixel[k][steps] for k in ("q=5", "raw", "unchanged", P1_LITERAL)},
                closer,
                caveat=CAVEAT,
            ),
            Target(
                f"q = 5: at most {cfg.vanish_target:.0%} of true obstacles vanish or merge over "
                "20 steps of the (25, −25) turn",
                vanish_rate,
                vanish_rate <= cfg.vanish_target,
                caveat=CAVEAT,
            ),
            Target(
                f"the same with the novelty-gated q = 5 denoiser (beyond P1): at most "
                f"{cfg.vanish_target:.0%} vanish or merge",
                measured["q5_gated_vanished_rate"],
                measured["q5_gated_vanished_rate"] <= cfg.vanish_target,
                caveat=f"beyond P1: the denoiser's novelty gate; {CAVEAT}",
            ),
        ],
        figures=figures,
        tables={"rollout errors": table},
        notes=describe(cfg.scale, cfg.steps, measured),
    )


def run(ctx: RunContext) -> ExperimentResult:
    """Simulate the turn raw and denoised and score it against the truth."""
    cfg = Fig7Config.for_scale(ctx.scale)
    measured = measure(ctx, cfg)
    return result(cfg, measured, figures(ctx, cfg, measured))


STAGES = functools.partial(S.config_stages, Fig7Config, forward_runs=1, denoiser_runs=1)
"""The training stages ``measure`` asks for (built ahead by ``reproduce``)."""
EXPERIMENT = register(Experiment(ID, "p1", TITLE, run, STAGES))
