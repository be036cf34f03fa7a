"""P2's goal-directed runs on validation circles: the set-ups P2's choices are made on (no targets).

Choices are made here, never on the shipped circle of ``p2.table1`` (issue 14). The set-ups
(:mod:`anticipation.world.validation`): circles of P2 Fig. 1's kind with other radii, brick
counts, spacings and brick angles, the robot near the centre with a random heading
(``validation_circles``), and one goal seed per circle from a stream of its own
(``validation_goal_seeds``), so that neither scenes nor goals, world noise and planner draws
are Table 1's. On each circle every method of :data:`~._goal_runs.METHODS` runs Table 1's
protocol (:func:`~._goal_runs.goal_sequence`) with the run's sector model.

Configurations compared: the choice ``p2.table1`` made while looking at Table 1, CEM planning
against the wheel-speed noise the robot measured in its p2-train data
(:func:`~._goal_runs.measured_speed_noise`, ``"measured"``, the default), against plain CEM on
the nominal cost (``"plain"``, σ = 0; :class:`~anticipation.simulate.goal.CrossEntropy`). The
noise reaches only CEM, so SA and Powell run once and their rows stand in both
configurations. Both CEM configurations see the same goals, world-noise seeds and planner
draws. Rows per method and configuration are Table 1's (:mod:`._table1_rows`).

Decision: on each of exact hits, within one pixel, closer, right direction, error per link and
links, the configuration with the better CEM value; the validation *supports* the one better
on more rows, and *clearly* when at least one of its rows is better by over two standard
errors of the difference and none is worse by that much. Reported without targets: these
numbers decide choices, they are not a reproduction result; the shipped circle is reported
once, with the chosen configuration, by ``p2.table1``.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import numpy as np

from anticipation.experiments.base import (
    Experiment,
    ExperimentResult,
    Figure,
    RunContext,
    register,
)
from anticipation.experiments.p2 import _pipeline as P
from anticipation.experiments.p2._goal_runs import METHODS, goal_sequence, measured_speed_noise
from anticipation.experiments.p2._table1_outputs import LABELS
from anticipation.experiments.p2._table1_rows import ROWS, standard_errors, summarise

ID = "p2.validation"
TITLE = "P2 goal-directed runs on validation circles (the tuning set; no targets)"
CONFIGURATIONS = ("measured", "plain")
"""CEM against the measured wheel-speed noise (``p2.table1``'s default), and plain CEM."""
DEFAULT = "measured"
"""The configuration ``p2.table1`` uses."""
DECISION_ROWS = ("exact", "within_one", "closer", "right_direction", "mse_per_link", "mean_links")
"""The rows the decision compares (keys of :func:`~._table1_rows.summarise`)."""
CLEAR_SE = 2.0
BASE = P.P2Config.PER_SCALE
"""P2's shared sizes per scale; the validation sets its own goal runs."""
"""A row's difference counts as clear beyond this many standard errors of the difference."""


@dataclasses.dataclass(frozen=True)
class ValidationConfig(P.P2Config):
    """Sizes of ``p2.validation``: P2's shared sizes, with the validation's own goal runs.

    ``goal_sequences`` × ``goal_runs`` runs per method on each of ``circles`` circles.

    Attributes:
        circles: validation circles (each with its own goal seed).
        validation_seed: seed of the circles and their goal seeds (not the run's seed).
    """

    circles: int = 3
    validation_seed: int = 7301

    PER_SCALE: ClassVar[dict[str, dict[str, Any]]] = {
        # circles × goal_sequences × goal_runs runs per method and configuration
        "tiny": BASE["tiny"] | dict(circles=1, goal_sequences=1, goal_runs=2),
        "quick": BASE["quick"] | dict(circles=3, goal_sequences=1, goal_runs=4),
        "paper": BASE["paper"] | dict(circles=8, goal_sequences=2, goal_runs=25),
    }


def _jobs(
    ctx: RunContext, cfg: ValidationConfig, scenes: list, seeds: list[int], noise: dict[str, float]
) -> list[dict[str, Any]]:
    """One :func:`goal_sequence` job per configuration, method, circle and sequence."""
    model_dir = str(P.model_dir(ctx, cfg))
    return [
        {
            "configuration": c,
            "method": m,
            "sequence": s,
            "n_runs": cfg.goal_runs,
            "seed": seed,
            "circle": k,
            "model_dir": model_dir,
            "scene": scene,
            "start": (scene.robot.x, scene.robot.y, scene.robot.heading),
            "max_links": cfg.goal_max_links,
            "anneal_max_iter": cfg.anneal_max_iter,
            "min_distance_px": P.too_close_px().tolist(),
            "speed_noise_mm_s": noise[c],
        }
        for c in CONFIGURATIONS
        for m in METHODS
        if m == "cem" or c == CONFIGURATIONS[0]  # the noise reaches only CEM
        for k, (scene, seed) in enumerate(zip(scenes, seeds, strict=True))
        for s in range(cfg.goal_sequences)
    ]


def decide(rows: dict[str, dict], se: dict[str, dict]) -> dict[str, Any]:
    """Compare CEM's rows (``rows``, standard errors ``se``) per configuration (see Decision)."""
    higher = {key: hi for key, _, hi in ROWS}
    a, b = CONFIGURATIONS
    per_row, wins = {}, {a: 0, b: 0}
    clear = {a: False, b: False}
    for key in DECISION_ROWS:
        diff = rows[a][key] - rows[b][key]
        err = float(np.hypot(se[a][key], se[b][key]))
        better = None
        if np.isfinite(diff) and diff != 0:
            better = a if (diff > 0) == higher[key] else b
            wins[better] += 1
            clear[better] |= bool(np.isfinite(err) and abs(diff) > CLEAR_SE * err)
        per_row[key] = {"difference": float(diff), "se": err, "better": better}
    supports = a if wins[a] > wins[b] else b if wins[b] > wins[a] else None
    other = b if supports == a else a
    return {
        "per_row": per_row,
        "rows_won": wins,
        "supports": supports,
        "clearly": bool(supports is not None and clear[supports] and not clear[other]),
        "default": DEFAULT,
        "agrees_with_default": supports in (None, DEFAULT),
    }


def measure(ctx: RunContext, cfg: ValidationConfig) -> dict[str, Any]:
    """Every goal sequence on every validation circle; rows per configuration and method."""
    from anticipation.world.validation import validation_circles, validation_goal_seeds

    scenes = validation_circles(cfg.validation_seed, cfg.circles)
    seeds = validation_goal_seeds(cfg.validation_seed, cfg.circles)
    noise = {"measured": measured_speed_noise(P.load(ctx, "p2-train")), "plain": 0.0}
    jobs = _jobs(ctx, cfg, scenes, seeds, noise)
    outs = ctx.map(goal_sequence, jobs, desc=f"{ID} goal runs")
    runs: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for job, recs in zip(jobs, outs, strict=True):
        runs.setdefault((job["configuration"], job["method"]), []).extend(recs)
    for c in CONFIGURATIONS[1:]:  # SA and Powell ran once: the same runs in every configuration
        for m in METHODS:
            runs.setdefault((c, m), runs[(CONFIGURATIONS[0], m)])
    rows = {c: {m: summarise(runs[(c, m)]) for m in METHODS} for c in CONFIGURATIONS}
    se = {c: {m: standard_errors(runs[(c, m)]) for m in METHODS} for c in CONFIGURATIONS}
    return {
        "noise": noise,
        "scenes": scenes,
        "goal_seeds": seeds,
        "rows": rows,
        "se": se,
        "decision": decide(
            {c: rows[c]["cem"] for c in CONFIGURATIONS}, {c: se[c]["cem"] for c in CONFIGURATIONS}
        ),
    }


def figures(ctx: RunContext, cfg: ValidationConfig, measured: dict[str, Any]) -> list[Figure]:
    """None: the validation numbers decide choices, they are not shown as figures."""
    return []


def _tables(measured: dict[str, Any]) -> dict[str, list[dict[str, Any]]]:
    rows, se, per_row = measured["rows"], measured["se"], measured["decision"]["per_row"]
    a, b = CONFIGURATIONS

    def cell(c: str, m: str, key: str) -> str:
        return f"{rows[c][m][key]:.3g} ± {se[c][m][key]:.2g}"

    table = [
        {"row": label}
        | {LABELS[m]: cell(a, m, key) for m in METHODS[:-1]}
        | {f"CEM ({c})": cell(c, "cem", key) for c in CONFIGURATIONS}
        | {f"{a} − {b}": f"{per_row[key]['difference']:+.3g} ± {per_row[key]['se']:.2g}"}
        for key, label, _ in ROWS
        if key in per_row
    ]
    circles = [
        {"circle": k + 1, "scene": s.name, "bricks": len(s.bricks), "description": s.description}
        for k, s in enumerate(measured["scenes"])
    ]
    return {"validation rows": table, "validation circles": circles}


def result(
    cfg: ValidationConfig, measured: dict[str, Any], figures: list[Figure]
) -> ExperimentResult:
    """The rows per configuration and method, the decision and the tables (no targets)."""
    d, noise = measured["decision"], measured["noise"]
    n = measured["rows"][DEFAULT]["cem"]["n_runs"]
    verdict = (
        f"the validation supports {d['supports']!r}{' clearly' if d['clearly'] else ''}"
        if d["supports"]
        else "the validation supports neither configuration"
    )
    return ExperimentResult(
        id=ID,
        title=TITLE,
        values={
            "configurations": {
                c: {
                    "cem_speed_noise_mm_s": noise[c],
                    "rows": measured["rows"][c],
                    "standard_errors": measured["se"][c],
                }
                for c in CONFIGURATIONS
            },
            "decision": d,
            "circles": [s.name for s in measured["scenes"]],
            "goal_seeds": measured["goal_seeds"],
            "runs_per_method": n,
        },
        figures=figures,
        tables=_tables(measured),
        notes=P.scale_note(cfg)
        + f" Validation circles (world/validation.py, seed {cfg.validation_seed}), not P2's "
        f"circle: {cfg.circles} circle(s) × {cfg.goal_sequences} sequence(s) × {cfg.goal_runs} "
        f"runs = {n} runs per method and configuration; chains up to {cfg.goal_max_links} "
        f"links. Configurations: 'measured' = CEM against the wheel-speed noise measured in "
        f"p2-train (σ = {noise['measured']:.2f} mm/s, p2.table1's default), 'plain' = CEM on "
        "the nominal cost; SA and Powell do not see the noise, so their runs are the same in "
        f"both. On the rows {', '.join(DECISION_ROWS)}, {verdict} (the default is "
        f"{DEFAULT!r}). Rows as in p2.table1; values are mean ± standard error. The shipped "
        "circle is reported once, with the default, in p2.table1.",
    )


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring)."""
    cfg = ValidationConfig.for_scale(ctx.scale)
    measured = measure(ctx, cfg)
    return result(cfg, measured, figures(ctx, cfg, measured))


EXPERIMENT = register(Experiment(id=ID, paper="p2", title=TITLE, run=run, stages=P.stages))
