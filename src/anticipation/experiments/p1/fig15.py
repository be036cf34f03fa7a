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
turns passages into dead ends is the part of P1's figure that the noise term changes. Beyond
P1, the default sweep once more with the denoisers' novelty gate (``novelty_gate``, issue 15).

Targets (issue 14), on the default sweep: (1) mean errors <= 1 among the dead ends and among
the passages for every q in 1..5; (2) q = 0 turns dead ends into passages: the mean dead-end
errors at q = 0 exceed those at every q in 1..5; (3) too large a q turns passages into dead
ends: the mean passage errors at the largest q swept (> 5) exceed those at every q in 1..5.
Each needs every q in 1..5 measured (so the grids of quick and paper scale contain them). The
gated sweep has the same three targets of its own, caveated "beyond P1".
"""

from __future__ import annotations

import dataclasses
import functools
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
from anticipation.experiments.p1 import _judgments as J
from anticipation.experiments.p1 import _stages as S
from anticipation.experiments.p1._config import P1Config
from anticipation.experiments.p1._deadends import AVOIDANCE_STEP_CAP, class_summary, errors_per_q
from anticipation.simulate.plans import AvoidancePlan

ID = "p1.fig15"
TITLE = "P1 Fig. 15: classification errors versus the denoiser's q"
GOOD_RANGE = (1, 5)
MAX_MEAN_ERRORS = 1.0


@dataclasses.dataclass(frozen=True)
class Fig15Config(P1Config):
    """Sizes, protocol and target thresholds of P1 Fig. 15.

    Attributes:
        qs: the q values swept (P1 shows the range 0 ... beyond 5; the exact grid is not
            given). The targets need every q in 1..5 and both ends; every q trains its own
            mixtures (the Neural Gas start is shared), so quick scale adds only q = 20 beyond
            them.
        denoiser_runs: denoiser trainings per q (``None``: all of the scale's, P1's six
            combinations at paper scale; quick scale trains one per q).
        step_cap: steps per simulation at most, as in Fig. 13
            (:data:`~anticipation.experiments.p1._deadends.AVOIDANCE_STEP_CAP`).
        good_range: P1's good range of q.
        max_mean_errors: most mean errors per class at every q of ``good_range``.
    """

    qs: tuple[int, ...] = (0, 1, 2, 3, 4, 5, 20)
    denoiser_runs: int | None = 1
    step_cap: int = AVOIDANCE_STEP_CAP["quick"]
    good_range: tuple[int, int] = GOOD_RANGE
    max_mean_errors: float = MAX_MEAN_ERRORS

    PER_SCALE = {
        "tiny": {"qs": (0, 5), "step_cap": AVOIDANCE_STEP_CAP["tiny"]},
        "quick": {"step_cap": AVOIDANCE_STEP_CAP["quick"]},
        "paper": {
            "qs": (0, 1, 2, 3, 4, 5, 8, 12, 20),
            "denoiser_runs": None,
            "step_cap": AVOIDANCE_STEP_CAP["paper"],
        },
    }


def measure(ctx: RunContext, cfg: Fig15Config) -> dict[str, Any]:
    """Judge the 16 setups with the denoisers of every q, with s² and with s² = 0.

    Returns:
        ``qs``, ``tasks`` (``(q, training run)`` of the default sweep), ``err`` (its
        :func:`~anticipation.experiments.p1._deadends.errors_per_q`), ``summary`` and
        ``p1_literal`` (the mean/min/max errors per class and q of the default and the s² = 0
        sweep) and ``novelty_gate`` (the same of the default sweep with the denoisers' novelty
        gate, beyond P1, and its ``novelty_quantile``).
    """
    scenes = J.observe_group(ctx, "p1-deadend")
    qs = list(cfg.qs)
    plan = AvoidancePlan(max_steps=cfg.step_cap)
    cut = cfg.denoiser_runs
    tasks = [(q, tr) for q in qs for tr in J.training_runs(ctx, q=q, denoiser_runs=cut)]
    n = len(tasks)
    literal = [
        (q, dataclasses.replace(tr, label=f"{tr.label} s²=0", prediction_noise=0.0))
        for q, tr in tasks
    ]
    gate = J.novelty_quantile(ctx)  # beyond P1: the same denoisers with their novelty gate
    gated = list(zip([q for q, _ in tasks], J.gated_runs(ctx, [t for _, t in tasks]), strict=True))
    runs = [tr for _, tr in tasks + literal + gated]
    outs = J.map_plan(ctx, plan, runs, scenes, keep=False, desc=f"{ID} q sweep")
    err = errors_per_q(qs, tasks, outs[:n], scenes.labels)
    literal_err = errors_per_q(qs, literal, outs[n : 2 * n], scenes.labels)
    gated_err = errors_per_q(qs, gated, outs[2 * n :], scenes.labels)
    return {
        "qs": qs,
        "tasks": tasks,
        "err": err,
        "summary": class_summary(qs, err),
        "p1_literal": class_summary(qs, literal_err),
        "novelty_gate": {**class_summary(qs, gated_err), "novelty_quantile": gate},
    }


def figures(ctx: RunContext, cfg: Fig15Config, measured: dict[str, Any]) -> list[Figure]:
    """Errors versus q per class, with the s² = 0 sweep dashed."""
    from anticipation.experiments.p1._deadend_figures import q_sweep_figure

    values = {**measured["summary"], **{k: measured[k] for k in ("p1_literal", "novelty_gate")}}
    return [q_sweep_figure(ctx, measured["qs"], values)]


def result(cfg: Fig15Config, measured: dict[str, Any], figures: list[Figure]) -> ExperimentResult:
    """The three targets of the module docstring and the result."""
    qs, tasks, err = measured["qs"], measured["tasks"], measured["err"]
    n = len(tasks)
    values = {"q": qs, "runs_per_q": n // len(qs), **measured["summary"]}
    values["p1_literal"], values["novelty_gate"] = measured["p1_literal"], measured["novelty_gate"]
    table = []
    lit, gate = values["p1_literal"], values["novelty_gate"]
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
                "gated: dead-end / passage errors (mean)": f"{gate['dead_end']['mean'][i]:.2f} / "
                f"{gate['passage']['mean'][i]:.2f}",
            }
        )
    targets = q_targets(qs, values, cfg.good_range, cfg.max_mean_errors)
    for target in targets:  # the runs of one q: what every q's errors rest on
        target.caveat = J.runs_caveat([tr for q, tr in tasks if q == qs[0]])
    for target in q_targets(qs, gate, cfg.good_range, cfg.max_mean_errors):
        target.description = f"the same with the novelty-gated denoiser: {target.description}"
        target.caveat = f"beyond P1: denoiser novelty gate at quantile {gate['novelty_quantile']}"
        targets.append(target)
    notes = (
        f"q values {qs} at scale {cfg.scale} with {n // len(qs)} training run(s) each (P1: six "
        "runs; the paper's q grid is not stated). Errors out of 8 dead ends and 8 passages; "
        "an undecided simulation counts as an error."
    )
    return ExperimentResult(
        id=ID,
        title=TITLE,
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


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring)."""
    cfg = Fig15Config.for_scale(ctx.scale)
    measured = measure(ctx, cfg)
    return result(cfg, measured, figures(ctx, cfg, measured))


def q_targets(
    qs: list[int],
    values: dict,
    good_range: tuple[int, int] = GOOD_RANGE,
    max_mean_errors: float = MAX_MEAN_ERRORS,
) -> list[Target]:
    """The three targets of the module docstring from the per-q mean errors in ``values``.

    Args:
        qs: the q values swept.
        values: ``{"dead_end"|"passage": {"mean": [per q]}}``.
        good_range: P1's good q range, every q of which must be swept.
        max_mean_errors: most mean errors per class at every q of ``good_range``.
    """
    lo, hi = good_range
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
            f"mean errors <= {max_mean_errors:g} among the dead ends and among the passages "
            f"for {every}",
            measured={"worst mean errors": worst, **note},
            meets=complete and worst <= max_mean_errors,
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


STAGES = functools.partial(S.config_stages, Fig15Config)
"""The training stages ``measure`` asks for (built ahead by ``reproduce``)."""
EXPERIMENT = register(Experiment(ID, "p1", TITLE, run, STAGES))
