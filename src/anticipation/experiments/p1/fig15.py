"""P1 Fig. 15: classification errors of the simulated obstacle avoidance versus q (P1 §4.2).

The denoiser's number of principal components q decides how strongly a predicted patch is
pulled onto the training manifold. P1: for q between 1 and 5 the classification was good; with
q = 0 (projection onto the nearest unit's centre) obstacles vanished or froze, turning dead ends
into passages; with large q denoising was too weak and new obstacles appeared, turning passages
into dead ends. For each q the denoiser is trained again (same data, same seeds per training
run), and the 16 setups are judged as in Fig. 13; errors are counted separately for the 8 dead
ends and the 8 passages (mean, min and max over the training runs).

The denoisers choose their units with the forward model's measured prediction noise
(``PatchDenoiser.prediction_noise``, the pipeline default); the same sweep with P1's unit
choice taken literally (s² = 0) is reported beside it as ``p1_literal``, since the way large q
turns passages into dead ends is the part of P1's figure that the noise term changes.

Targets (issue 14), on the default sweep: (1) mean errors <= 1 among the dead ends and among
the passages for every q in 1..5; (2) q = 0 turns dead ends into passages: the mean dead-end
errors at q = 0 exceed those at every q in 1..5; (3) too large a q turns passages into dead
ends: the mean passage errors at the largest q swept (> 5) exceed those at every q in 1..5.
Each needs every q in 1..5 measured (so the grids of quick and paper scale contain them).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from anticipation.experiments.base import (
    Experiment,
    ExperimentResult,
    Figure,
    RunContext,
    Target,
    register,
)
from anticipation.experiments.p1 import _judgments as J
from anticipation.experiments.p1.fig13 import STEP_CAP, score
from anticipation.simulate.plans import AvoidancePlan

ID = "p1.fig15"
Q_PER_SCALE = {
    "tiny": [0, 5],
    "quick": [0, 1, 2, 3, 4, 5, 20],
    "paper": [0, 1, 2, 3, 4, 5, 8, 12, 20],
}
"""The q values swept per scale (P1 shows the range 0 ... beyond 5; the exact grid is not
given). The targets need every q in 1..5 and both ends; every q trains its own mixtures (the
Neural Gas start is shared), so quick scale adds only q = 20 beyond them."""
DENOISER_RUNS_PER_SCALE = {"tiny": 1, "quick": 1, "paper": None}
"""Denoiser trainings per q (``None``: all of the scale's, i.e. P1's six combinations at paper
scale); each q needs its own mixtures, so quick scale trains one per q."""
GOOD_RANGE = (1, 5)
MAX_MEAN_ERRORS = 1.0


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring)."""
    scenes = J.observe_group(ctx, "p1-deadend")
    qs = Q_PER_SCALE[ctx.scale]
    plan = AvoidancePlan(max_steps=STEP_CAP[ctx.scale])
    cut = DENOISER_RUNS_PER_SCALE[ctx.scale]
    tasks = [(q, tr) for q in qs for tr in J.training_runs(ctx, q=q, denoiser_runs=cut)]
    n = len(tasks)
    literal = [
        (q, dataclasses.replace(tr, label=f"{tr.label} s²=0", prediction_noise=0.0))
        for q, tr in tasks
    ]
    runs = [tr for _, tr in tasks + literal]
    outs = J.map_plan(ctx, plan, runs, scenes, keep=False, desc=f"{ID} q sweep")
    err = _errors(qs, tasks, outs[:n], scenes.labels)
    values = {"q": qs, "runs_per_q": n // len(qs), **_summary(qs, err)}
    values["p1_literal"] = _summary(qs, _errors(qs, literal, outs[n:], scenes.labels))
    table = []
    lit = values["p1_literal"]
    for i, q in enumerate(qs):
        table.append(
            {
                "q": q,
                "dead-end errors (mean)": values["dead_end"]["mean"][i],
                "dead-end errors (min-max)": f"{values['dead_end']['min'][i]:g}-"
                f"{values['dead_end']['max'][i]:g}",
                "passage errors (mean)": values["passage"]["mean"][i],
                "passage errors (min-max)": f"{values['passage']['min'][i]:g}-"
                f"{values['passage']['max'][i]:g}",
                "steps, 16 setups (mean)": float(np.mean(err[q]["steps"])),
                "s² = 0: dead-end / passage errors (mean)": f"{lit['dead_end']['mean'][i]:.2f} / "
                f"{lit['passage']['mean'][i]:.2f}",
            }
        )
    targets = _targets(qs, values)
    for target in targets:  # the runs of one q: what every q's errors rest on
        target.caveat = J.runs_caveat([tr for q, tr in tasks if q == qs[0]])
    figures = [_figure(ctx, qs, values)]
    notes = (
        f"q values {qs} at scale {ctx.scale} with {n // len(qs)} training run(s) each (P1: six "
        "runs; the paper's q grid is not stated). Errors out of 8 dead ends and 8 passages; "
        "an undecided simulation counts as an error."
    )
    return ExperimentResult(
        id=ID,
        title="P1 Fig. 15: classification errors versus the denoiser's q",
        values=values,
        paper={
            "good_q": "1..5",
            "q0": "dead ends become passages",
            "large_q": "passages become dead ends",
        },
        targets=targets,
        figures=figures,
        tables={"errors per q": table},
        notes=notes,
    )


def _targets(qs: list[int], values: dict) -> list[Target]:
    """The three targets of the module docstring from the per-q mean errors in ``values``."""
    lo, hi = GOOD_RANGE
    good = [i for i, q in enumerate(qs) if lo <= q <= hi]
    complete = sorted(qs[i] for i in good) == list(range(lo, hi + 1))
    missing = sorted(set(range(lo, hi + 1)) - set(qs))
    dead, pas = values["dead_end"]["mean"], values["passage"]["mean"]
    worst = max((max(dead[i], pas[i]) for i in good), default=float("nan"))
    good_dead = max((dead[i] for i in good), default=float("nan"))
    good_pas = max((pas[i] for i in good), default=float("nan"))
    q0 = dead[qs.index(0)] if 0 in qs else float("nan")
    k_big = int(np.argmax(qs))
    big = pas[k_big]
    every = f"every q in {lo}..{hi}"
    note = {"q not measured": missing} if missing else {}
    return [
        Target(
            f"mean errors <= {MAX_MEAN_ERRORS:g} among the dead ends and among the passages "
            f"for {every}",
            measured={"worst mean errors": worst, **note},
            meets=complete and worst <= MAX_MEAN_ERRORS,
            paper="good classification for q = 1..5",
        ),
        Target(
            f"q = 0 turns dead ends into passages: mean dead-end errors at q = 0 higher than "
            f"at {every}",
            measured={"q = 0": q0, f"highest at q = {lo}..{hi}": good_dead, **note},
            meets=bool(complete and q0 > good_dead),
            paper="q = 0: dead ends turned into passages",
            basis="paper",
        ),
        Target(
            f"too large a q turns passages into dead ends: mean passage errors at the largest "
            f"q swept (> {hi}) higher than at {every}",
            measured={f"q = {qs[k_big]}": big, f"highest at q = {lo}..{hi}": good_pas, **note},
            meets=bool(complete and qs[k_big] > hi and big > good_pas),
            paper="large q: passages turned into dead ends",
            basis="paper",
        ),
    ]


def _errors(qs: list[int], tasks: list, outs: list, labels: list) -> dict:
    """Per q: the dead-end and passage errors and the steps of each training run."""
    err = {q: {"dead_end": [], "passage": [], "steps": []} for q in qs}
    for (q, _), o in zip(tasks, outs, strict=True):
        e = score(o["verdicts"], labels)
        err[q]["dead_end"].append(len(e["dead_end"]))
        err[q]["passage"].append(len(e["passage"]))
        err[q]["steps"].append(int(np.sum(o["steps"])))
    return err


def _summary(qs: list[int], err: dict) -> dict:
    """``{"dead_end"|"passage": {"mean"|"min"|"max": [per q]}}`` over the training runs."""
    out = {}
    for cls in ("dead_end", "passage"):
        out[cls] = {k: [] for k in ("mean", "min", "max")}
        for q in qs:
            v = np.array(err[q][cls], dtype=np.float64)
            out[cls]["mean"].append(float(v.mean()))
            out[cls]["min"].append(float(v.min()))
            out[cls]["max"].append(float(v.max()))
    return out


def _figure(ctx, qs, values) -> Figure:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(7, 2.8), sharey=True)
    for ax, cls, title in zip(
        axes, ("dead_end", "passage"), ("dead ends", "passages"), strict=True
    ):
        m = np.array(values[cls]["mean"])
        ax.errorbar(
            qs,
            m,
            yerr=[m - np.array(values[cls]["min"]), np.array(values[cls]["max"]) - m],
            fmt="o-",
            ms=3,
            capsize=2,
            label="measured prediction noise s²",
        )
        ax.plot(qs, values["p1_literal"][cls]["mean"], "s--", ms=3, label="s² = 0 (P1 literally)")
        ax.set_title(title)
        ax.set_xlabel("q (principal components)")
    axes[0].set_ylabel("classification errors (of 8)")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    rel = ctx.save_figure(fig, "p1_fig15_errors_vs_q.png", dpi=110)
    return Figure(
        rel,
        "P1 Fig. 15: classification errors over the dead ends (left) and passages (right) versus "
        "q; mean over training runs, bars min/max; dashed: the same with P1's unit choice "
        "taken literally (s² = 0). P1: good for q = 1..5, dead ends lost at q = 0, passages "
        "lost at large q.",
    )


EXPERIMENT = register(
    Experiment(
        id=ID,
        paper="p1",
        title="P1 Fig. 15: classification errors versus the denoiser's q",
        run=run,
    )
)
