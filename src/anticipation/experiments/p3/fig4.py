"""P3 Fig. 4: tracking a cup that jumps from one place to another (P3 §III-B.1).

Paper: "Each large peak in the visual error indicates a big and fast movement of the object in
the robot's field of view. The robot reacts with a saccade in order to compensate for the
visual error. [...] After a saccade, the remaining visual error is smaller than 4–5 %."
Setup here: with ``a_s = a_f = -1`` the head tracks a cup that rests at a random position, then
moves within 0.25 s (2 samples at 7 Hz) to a new one 8–28° away, several times per trial.
The residual error of a jump is the observed visual error ``e_v = ||v_g - v_f^(obs)||`` at the
last sample before the next jump (or the end of the trial). Target (issue 6): median residual
below 4 % of the image (0.04 in normalised units) over at least 20 jumps.

What bounds the residual by construction: the step size. Once the head has caught up, the
selector keeps moving only while some basic action lowers ``V``; with ``a_s = a_f = -1``, ``V``
is the predicted error after the action's visual change over ``M1 = 4`` samples, so the head
stops as soon as the error is at most about half of that change per axis
(:func:`step_bound`, from the trained self-motion predictor). A residual below that bound says
the loop converged, not that it is precise: when the bound per axis (reported as
``residual_bound_by_step_size``) is near 4 %, the median of a loop that settles lies below 4 %
almost by construction (measured bounds: ``docs/results/p3.md``). Target that can fail (issue
14): the same median residual < 0.04 after jumps of sizes never taught nor used by the protocol
(``_jumps.UNTAUGHT_JUMP_DEG``: 28-30° in azimuth, seen from the neck; half the 60.9°
field of view is 30.45°, so the cup lands near the image's edge; a basic action turns the head
by 8°), where the head must compose a long saccade and settle before the next jump; a cup lost
or a head still moving counts against it (a residual where the cup is not seen counts as
infinite).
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
from anticipation.experiments.p3 import _pipeline as P

ID = "p3.fig4"
TARGET = 0.04
MIN_JUMPS = 20


@dataclasses.dataclass(frozen=True)
class Fig4Config(P.P3Config):
    """Fig. 4's config: P3's shared sizes (the models, ``jump_trials`` and ``jumps_per_trial``).

    The jump protocol itself is ``_jumps``'s (:data:`~anticipation.experiments.p3._jumps.JUMP_DEG`).
    """


def step_bound(m: P.P3Models) -> list[float]:
    """Half the largest visual change per axis of one basic action over ``M1`` samples.

    The residual at which no basic action lowers ``V`` any more (see the module docstring).
    """
    from anticipation.simulate.selector import PredictiveActionSelector

    sel = PredictiveActionSelector(m.self_motion)
    dv = np.array([sel.visual_effect(c, sel.m1) for c in range(sel.n_contexts)])
    return (np.abs(dv).max(axis=0) / 2).tolist()


def _median(residuals: np.ndarray) -> float:
    """Median residual, a residual where the cup was not seen counting as infinite."""
    return float(np.median(np.where(np.isfinite(residuals), residuals, np.inf)))


def measure(ctx: RunContext, cfg: Fig4Config) -> dict[str, Any]:
    """The residuals after every saccade, taught and untaught jumps, and the step bound."""
    m = P.models(ctx, cfg)
    runs = P.tracking_runs(ctx, cfg)
    residuals = np.concatenate([r["residuals"] for r in runs])
    untaught = np.concatenate(
        [np.asarray(r["residuals"], dtype=float) for r in P.untaught_jump_runs(ctx, cfg)]
    )
    return {
        "runs": runs,
        "residuals": residuals,
        "median": _median(residuals),
        "untaught": untaught,
        "median_untaught": _median(untaught),
        "bound": step_bound(m),
        "training": P.training_summary(m),
    }


def figures(ctx: RunContext, cfg: Fig4Config, measured: dict[str, Any]) -> list[Figure]:
    """Trial 1's visual error and joints, and the histogram of all residuals."""
    r0, residuals, median = measured["runs"][0], measured["residuals"], measured["median"]
    t = np.arange(len(r0["e_obs"]))
    plt = P.pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(7, 6.5), sharex=False)
    ax = axes[0]
    ax.plot(t, r0["e_obs"], "b-", lw=1, label="observed visual error $e_v$")
    for k in r0["jump_steps"]:
        ax.axvline(k, color="grey", lw=0.5, ls=":")
    ax.axhline(TARGET, color="r", lw=0.8, ls="--", label="4 %")
    ax.set_ylabel("$e_v$ (normalised)")
    ax.set_title(f"P3 Fig. 4(a): visual error while tracking jumps (trial 1, {cfg.scale})")
    ax.legend(fontsize=7)
    ax = axes[1]
    ax.plot(t, r0["joints"][:, 0], label="yaw (normalised)")
    ax.plot(t, r0["joints"][:, 1], label="pitch (normalised, + = down)")
    ax.set_ylabel("joint position")
    ax.set_xlabel("time step (1/7 s)")
    ax.set_title("P3 Fig. 4(d): head joint trajectories")
    ax.legend(fontsize=7)
    ax = axes[2]
    ax.hist(residuals[np.isfinite(residuals)], bins=15, color="C2")
    ax.axvline(TARGET, color="r", ls="--", lw=0.8)
    ax.axvline(median, color="k", lw=1, label=f"median {median:.3f}")
    ax.set_xlabel(f"residual error after a saccade (all {residuals.size} jumps)")
    ax.set_ylabel("jumps")
    ax.legend(fontsize=7)
    fig.tight_layout()
    rel = ctx.save_figure(fig, "p3_fig4.png", dpi=110)
    return [
        Figure(
            rel,
            "Paper: large peaks of the visual error at each fast movement of the cup, each "
            "compensated by a saccade, remaining error below 4-5 %. This run: observed "
            "visual error and joint trajectories of trial 1 (dotted: the jumps), and the "
            "residual error after every saccade of all trials.",
        )
    ]


def result(cfg: Fig4Config, measured: dict[str, Any], figures: list[Figure]) -> ExperimentResult:
    """The two residual targets and the result."""
    runs, residuals, median = measured["runs"], measured["residuals"], measured["median"]
    untaught, median_untaught = measured["untaught"], measured["median_untaught"]
    bound = measured["bound"]
    finite = np.where(np.isfinite(residuals), residuals, np.inf)
    lo, hi = P.UNTAUGHT_JUMP_DEG
    targets = [
        Target(
            f"median residual visual error after a saccade < {TARGET} over >= {MIN_JUMPS} jumps",
            {"median": median, "n_jumps": int(residuals.size)},
            bool(median < TARGET and residuals.size >= MIN_JUMPS),
            paper="< 4-5 %",
            basis="paper",
        ),
        Target(
            f"median residual visual error < {TARGET} over >= {MIN_JUMPS} jumps of sizes never "
            f"taught nor used above ({lo:g}-{hi:g}° in azimuth; a cup not seen counts as "
            "infinite)",
            {
                "median": median_untaught,
                "n_jumps": int(untaught.size),
                "not seen": int(np.sum(~np.isfinite(untaught))),
            },
            bool(median_untaught < TARGET and untaught.size >= MIN_JUMPS),
            paper="< 4-5 %",
        ),
    ]
    return ExperimentResult(
        id=ID,
        title="P3 Fig. 4: tracking a jumping cup",
        values={
            "median_residual": median,
            "residuals": residuals.tolist(),
            "n_jumps": int(residuals.size),
            "n_trials": len(runs),
            "fraction_below_4pct": float(np.mean(finite < TARGET)),
            "residual_bound_by_step_size": bound,
            "fraction_within_step_bound": float(np.mean(finite <= float(np.hypot(*bound)) + 1e-12)),
            "median_residual_untaught_jumps": median_untaught,
            "residuals_untaught_jumps": untaught.tolist(),
            "peak_errors": [float(np.nanmax(r["e_obs"])) for r in runs],
            "training": measured["training"],
        },
        paper={"residual_after_saccade": "< 4-5 %"},
        targets=targets,
        figures=figures,
        notes=P.scale_note(cfg)
        + f" {len(runs)} trial(s) of {len(runs[0]['residuals'])} jumps each. By construction "
        "the residual is bounded by the step size: half the visual change of one basic action "
        "over M1 = 4 samples (the selector prefers idle once no basic action reduces V), "
        f"{bound[0]:.3f} in x and {bound[1]:.3f} in y here; the second target uses jumps of "
        f"{lo:g}-{hi:g}° that neither the teaching nor the first target used.",
    )


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring): measure, draw, judge."""
    cfg = Fig4Config.for_scale(ctx.scale)
    measured = measure(ctx, cfg)
    return result(cfg, measured, figures(ctx, cfg, measured))


EXPERIMENT = register(
    Experiment(
        id=ID, paper="p3", title="P3 Fig. 4: tracking with fast jumps", run=run, stages=P.stages
    )
)
