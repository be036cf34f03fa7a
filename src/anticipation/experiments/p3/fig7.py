"""P3 Fig. 7: keeping track of a cup hidden behind a sheet of paper (P3 §III-B.4).

Paper: "The object of interest (green cup) was moved behind another object (a piece of paper)
[...] The loss of the observed visual feature due to occlusion is represented by
``v_f^(obs) = [-1 -1]``. In such situations, the system relies on the predicted feature
``v_f^(pred)`` [...] and generates the motor commands to follow it"; traditional systems "stop
moving entirely". Here, per trial: the head tracks a cup that crosses sideways at constant
speed behind a 12 cm wide sheet. Five runs of the same crossing (same noise,
``_scenarios.OCCLUSION_MODES``): P3 with the predicted feature (self-motion compensated,
:class:`~anticipation.simulate.selector.FeatureSource`), the literal variant (window fed as
observed), and three baselines: the head stops while the cup is lost (P3's "traditional
systems"), the last observation held, and constant-velocity extrapolation of the observed
window (both compensated for self-motion like P3's prediction, so only the prediction differs).
Targets (issues 6 and 14): the observed visual error when the cup reappears is smaller with
P3's prediction than with each baseline in most trials (one target per baseline).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from anticipation._seeding import resolve_rng
from anticipation.experiments.base import (
    Experiment,
    ExperimentResult,
    Figure,
    RunContext,
    Target,
    register,
)
from anticipation.experiments.p3 import _pipeline as P

ID = "p3.fig7"
MODES = ("predict", "literal", "hold", "velocity", "stop")
BASELINES = {
    "stop": "a baseline that stops while the cup is lost",
    "hold": "holding the last observation",
    "velocity": "constant-velocity extrapolation of the observed window",
}


@dataclasses.dataclass(frozen=True)
class Fig7Config(P.P3Config):
    """P3's shared sizes; Fig. 7 runs ``occlusion_trials`` crossings of the Fig. 7 set-up."""


def beats(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per trial, whether errors ``a`` beat ``b``: smaller, or ``b`` never saw the cup again.

    A ``nan`` error means the cup was not seen again before the trial ended; it never wins.

    Example:
        >>> beats(np.array([0.1, 0.3, np.nan, 0.2]), np.array([0.2, 0.1, 0.1, np.nan])).tolist()
        [True, False, False, True]
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return np.isfinite(a) & (~np.isfinite(b) | (a < b))


def measure(ctx: RunContext, cfg: Fig7Config) -> dict[str, Any]:
    """The crossings under every mode, their reappearance errors and the wins of P3."""
    m = P.models(ctx, cfg)
    seeds = [
        int(s) for s in resolve_rng(ctx.seed + 7).integers(0, 2**31, size=cfg.occlusion_trials)
    ]
    trials = ctx.map(P.occlusion_trial, [(m.directory, s) for s in seeds])
    err = {mode: np.array([tr[mode]["reappear_error"] for tr in trials]) for mode in MODES}
    valid = np.array([tr["stop"]["loss_length"] > 0 for tr in trials])
    return {
        "first_trial": trials[0],
        "err": err,
        "n_valid": int(valid.sum()),
        "wins": {b: int(np.sum(beats(err["predict"], err[b]) & valid)) for b in BASELINES},
        "wins_literal": int(np.sum(beats(err["literal"], err["stop"]) & valid)),
        "loss_lengths": [tr["predict"]["loss_length"] for tr in trials],
    }


def figures(ctx: RunContext, cfg: Fig7Config, measured: dict[str, Any]) -> list[Figure]:
    """Trial 1: the observed and predicted feature with P3, and the stopping baseline."""
    tr = measured["first_trial"]
    plt = P.pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.8))
    for mode, colour, label in (
        ("predict", "m", "P3 (predicted feature)"),
        ("stop", "grey", "baseline: stop while lost"),
    ):
        log = tr[mode]
        v_obs = np.asarray(log["v_obs"])[:, 0]
        v_used = np.asarray(log["v_used"])[:, 0]
        pred = np.asarray(log["predicted"], dtype=bool)
        t = np.arange(len(v_obs))
        if mode == "predict":
            ax.plot(t, v_obs, "b-", lw=1.5, label="$v_f^{(obs)}$ x, P3 run (-1: lost)")
            ax.plot(t[pred], v_used[pred], "o", color=colour, ms=3, label="$v_f^{(pred)}$ x")
        else:
            ax.plot(t, v_obs, "-", color=colour, lw=1, label=f"$v_f^{{(obs)}}$ x, {label}")
        ax.plot(t, np.asarray(log["v_true"])[:, 0], ":", color=colour, lw=0.8)
    ax.set_xlabel("time step (1/7 s)")
    ax.set_ylabel("x (normalised image)")
    ax.set_ylim(-1.1, 1.1)
    ax.set_title(f"P3 Fig. 7: occlusion (trial 1, {cfg.scale}; dotted: true cup position)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    rel = ctx.save_figure(fig, "p3_fig7.png", dpi=110)
    return [
        Figure(
            rel,
            "Paper: while the cup is behind the paper (v_f^(obs) = -1) the head follows the "
            "predicted feature (magenta). This run: trial 1, P3 with the predicted feature "
            "and the baseline that stops while the cup is lost.",
        )
    ]


def result(cfg: Fig7Config, measured: dict[str, Any], figures: list[Figure]) -> ExperimentResult:
    """One target per baseline, and the result."""
    wins, wins_literal, n_valid = measured["wins"], measured["wins_literal"], measured["n_valid"]
    err = measured["err"]
    targets = [
        Target(
            f"visual error at reappearance smaller with P3's predicted feature than with {what} "
            "in most trials",
            {"wins": wins[b], "trials": n_valid},
            bool(n_valid > 0 and wins[b] > n_valid / 2),
            paper="qualitative (one example)" if b == "stop" else None,
            caveat=(
                "P3's feature here is self-motion compensated, a variant beyond P3; the literal "
                f"variant beats stopping in {wins_literal} of {n_valid}"
            ),
        )
        for b, what in BASELINES.items()
    ]
    return ExperimentResult(
        id=ID,
        title="P3 Fig. 7: tracking through an occlusion",
        values={
            **{f"wins_vs_{b}": f"{wins[b]} of {n_valid}" for b in BASELINES},
            "wins_literal_vs_stop": f"{wins_literal} of {n_valid}",
            "median_reappear_error": {mode: float(np.nanmedian(err[mode])) for mode in MODES},
            "reappear_error": {mode: err[mode].tolist() for mode in MODES},
            "loss_length_steps": measured["loss_lengths"],
        },
        paper={"behaviour": "the head keeps following the hidden cup"},
        targets=targets,
        figures=figures,
        notes=P.scale_note(cfg)
        + f" Wins of P3 (self-motion compensated) against stopping {wins['stop']}, holding "
        f"the last observation {wins['hold']}, constant velocity {wins['velocity']}, of "
        f"{n_valid}; the literal variant against stopping {wins_literal} of {n_valid}.",
    )


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring): measure, draw, judge."""
    cfg = Fig7Config.for_scale(ctx.scale)
    measured = measure(ctx, cfg)
    return result(cfg, measured, figures(ctx, cfg, measured))


EXPERIMENT = register(
    Experiment(id=ID, paper="p3", title="P3 Fig. 7: occlusion handling", run=run, stages=P.stages)
)
