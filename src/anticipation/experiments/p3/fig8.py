"""P3 Fig. 8: switching from tracking to evasion and back (P3 §III-B.5).

Paper: "At the beginning of the interaction, there is a certain amount of visual error and
``a_s = -1``. The robot compensates for this error by saccading to the object. At timestep 34,
parameter ``a_s = 1``, changing the robot's behaviour from tracking to evasive movements. This
is indicated by the increasing visual error. At timestep 47, parameter ``a_s = -1`` [...] the
visual error decreases." Here: the same schedule, with a hand-held cup that starts off-centre
and drifts slowly. The visual error is evaluated with the cup's true projection (ground truth,
for evaluation), because under evasion the cup may leave the image. Targets (issues 6 and 14),
in every trial: evasion raises the error (the largest error in steps 34–47 exceeds the error at
step 34 by at least 0.05, 5 % of the image), and tracking brings it down again (the error at the
last step, 79, lies at least 0.05 below that largest error).
"""

from __future__ import annotations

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

ID = "p3.fig8"
RISE = 0.05


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring)."""
    m = P.models(ctx)
    n = P.sizes(ctx.scale)["switch_trials"]
    seeds = [int(s) for s in resolve_rng(ctx.seed + 8).integers(0, 2**31, size=n)]
    trials = ctx.map(P.switch_trial, [(m.directory, s) for s in seeds])
    e_switch = np.array([tr["e_switch"] for tr in trials])
    e_peak = np.array([tr["e_peak"] for tr in trials])
    e_back = np.array([tr["e_back"] for tr in trials])
    e_end = np.array([tr["e_end"] for tr in trials])
    rises = e_peak >= e_switch + RISE
    falls = e_end <= e_peak - RISE
    on, off, n_steps = P.SWITCH_STEPS
    plt = P.pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for k, tr in enumerate(trials[:3]):
        e = np.asarray(tr["e_true"])
        ax.plot(np.arange(len(e)), e, lw=1.2, label=f"trial {k + 1}")
    ax.axvspan(on, off, color="orange", alpha=0.2, label="$a_s = +1$ (evasion)")
    ax.set_xlabel("time step (1/7 s)")
    ax.set_ylabel("visual error (true cup projection)")
    ax.set_title(f"P3 Fig. 8: switching tracking / evasion ({ctx.scale})")
    ax.legend(fontsize=7)
    fig.tight_layout()
    rel = ctx.save_figure(fig, "p3_fig8.png", dpi=110)
    last = n_steps - 1
    targets = [
        Target(
            f"evasion raises the visual error (peak in steps {on}-{off} >= error at {on} + "
            f"{RISE}) in every trial",
            {"rises": int(rises.sum()), "trials": len(trials)},
            bool(rises.all()),
            paper="error increases after step 34",
        ),
        Target(
            f"tracking brings it down again (error at the last step, {last}, <= peak in steps "
            f"{on}-{off} - {RISE}) in every trial",
            {"falls": int(falls.sum()), "trials": len(trials)},
            bool(falls.all()),
            paper="error decreases after step 47",
        ),
    ]
    return ExperimentResult(
        id=ID,
        title="P3 Fig. 8: switching between tracking and evasion",
        values={
            "e_at_switch": e_switch.tolist(),
            "e_peak_evasion": e_peak.tolist(),
            "e_at_switch_back": e_back.tolist(),
            "e_end": e_end.tolist(),
            "rises": f"{int(rises.sum())} of {len(trials)}",
            "falls_again": f"{int(falls.sum())} of {len(trials)}",
        },
        paper={"switch_steps": [on, off]},
        targets=targets,
        figures=[
            Figure(
                rel,
                "Paper: the error rises once a_s switches to +1 at step 34 and falls after it "
                "returns to -1 at step 47. This run: the true visual error of up to three "
                "trials, the evasion phase shaded.",
            )
        ],
        notes=P.scale_note(ctx)
        + " Under evasion the cup often leaves the image; the selector then uses the feature "
        "predictor's output, which brings the head back once tracking resumes.",
    )


EXPERIMENT = register(
    Experiment(id=ID, paper="p3", title="P3 Fig. 8: behaviour switching", run=run)
)
