"""P1's judgments on validation scenes: the set-ups that choices are made on (no targets).

Hyperparameters, sizes and thresholds are chosen here, never on the shipped test set-ups of
P1 Figs. 8 and 11 (issue 14). The scenes come from :mod:`anticipation.world.validation`:
sixteen dead-end / passage set-ups of the kinds of Fig. 11 with other widths, depths, gaps,
radii and headings (labels checked on the true geometry), and fourteen distance set-ups of
Fig. 8's kind (one obstacle ahead at 20-85 cm in random orientations, random distractors).
Every training-run combination of the scale runs P1 §4.2's obstacle avoidance and the §4.1
approach on them, exactly as ``p1.fig13`` and ``p1.fig10`` do on the test set-ups.

Measured: misclassified set-ups per run (undecided counts as wrong), runs with every set-up
right, prediction steps; the distance fit (slope, R²) over the mean steps. Reported without
targets: these numbers decide choices, they are not a reproduction result.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from anticipation.experiments.base import (
    Experiment,
    ExperimentResult,
    Figure,
    RunContext,
    register,
    stable_hash,
)
from anticipation.experiments.p1 import _judgments as J
from anticipation.experiments.p1 import _stages as S
from anticipation.experiments.p1._config import P1Config
from anticipation.experiments.p1._scenes import SceneImages
from anticipation.simulate.plans import AvoidancePlan, DistancePlan

ID = "p1.validation"


@dataclasses.dataclass(frozen=True)
class ValidationConfig(P1Config):
    """Sizes of ``p1.validation``.

    Attributes:
        step_cap: steps per simulated obstacle avoidance at most (tiny 20, else 200).
        distance_step_cap: steps per simulated approach at most.
    """

    step_cap: int = 200
    distance_step_cap: int = 60

    PER_SCALE = {"tiny": {"step_cap": 20}, "quick": {}, "paper": {}}


def observe_scenes(ctx: RunContext, group: str, scenes: list) -> SceneImages:
    """Render and process validation ``scenes`` (cached by their contents)."""
    from anticipation.world.scene import scene_to_dict

    def build(tmp: Path) -> None:
        from anticipation.sensing.retina import Retina
        from anticipation.world.pioneer import PioneerWorld

        imgs, retina = [], None
        for scene in scenes:
            world = PioneerWorld(scene, seed=ctx.seed_for(ID, scene.name))
            retina = retina or Retina(world.camera)
            imgs.append(retina.process(world.observe()))
        np.savez(
            tmp / "scenes.npz",
            images=np.stack(imgs).astype(np.float32),
            center=np.array(retina.robot_center),
        )

    contents = stable_hash([scene_to_dict(s) for s in scenes])
    art = ctx.artifact("p1-validation-images", {"group": group, "contents": contents}, build)
    data = np.load(art / "scenes.npz")
    return SceneImages(
        names=[s.name for s in scenes],
        images=data["images"],
        labels=[s.label for s in scenes],
        distances_m=np.array([np.nan if s.distance_m is None else s.distance_m for s in scenes]),
        center=(float(data["center"][0]), float(data["center"][1])),
    )


def measure(ctx: RunContext, cfg: ValidationConfig) -> dict[str, Any]:
    """Judge the validation dead ends and distances with every training run.

    Returns:
        ``runs``; ``forward_alone`` and ``novelty_gate`` (the dead ends judged by each forward
        model without denoiser, and with the novelty-gated denoiser); ``dead`` (the observed
        dead-end scenes), ``outs`` (their avoidance per run) and ``wrong`` (misclassified
        set-ups per run, 1-based); ``steps`` (runs, distance scenes; ``nan`` where undecided)
        and ``mean`` (over runs) of the approach; the line's ``slope``, ``offset`` and ``r2``.
    """
    from anticipation.world.validation import validation_deadends, validation_distances

    runs = J.training_runs(ctx)
    dead = observe_scenes(ctx, "deadends", validation_deadends())
    outs = J.map_plan(
        ctx, AvoidancePlan(max_steps=cfg.step_cap), runs, dead, False, f"{ID} avoidance"
    )
    wrong = [
        [
            k + 1
            for k, (v, lab) in enumerate(zip(o["verdicts"], dead.labels, strict=True))
            if v != lab
        ]
        for o in outs
    ]
    side = J.side_judgments(ctx, AvoidancePlan(max_steps=cfg.step_cap), dead, ID, runs)
    dist = observe_scenes(ctx, "distances", validation_distances())
    plan = DistancePlan(max_steps=cfg.distance_step_cap)
    douts = J.map_plan(ctx, plan, runs, dist, False, f"{ID} approach")
    steps = np.array([o["steps"] for o in douts], dtype=np.float64)
    steps[np.array([[v is None for v in o["verdicts"]] for o in douts])] = np.nan
    finite = np.isfinite(steps)
    count = finite.sum(axis=0)
    total = np.where(finite, steps, 0).sum(axis=0)
    mean = np.where(count > 0, total / np.maximum(count, 1), np.nan)
    ok = np.isfinite(mean)
    d = dist.distances_m
    slope = offset = r2 = float("nan")
    if ok.sum() >= 2:
        slope, offset = np.polyfit(d[ok], mean[ok], 1)
        resid = np.sum((mean[ok] - (slope * d[ok] + offset)) ** 2)
        r2 = 1 - resid / max(float(np.sum((mean[ok] - mean[ok].mean()) ** 2)), 1e-12)
    return {
        "runs": runs,
        **side,  # forward_alone, novelty_gate
        "dead": dead,
        "outs": outs,
        "wrong": wrong,
        "steps": steps,
        "mean": mean,
        "slope": slope,
        "offset": offset,
        "r2": r2,
    }


def figures(ctx: RunContext, cfg: ValidationConfig, measured: dict[str, Any]) -> list[Figure]:
    """None: the validation numbers decide choices, they are not shown as figures."""
    return []


def result(
    cfg: ValidationConfig, measured: dict[str, Any], figures: list[Figure]
) -> ExperimentResult:
    """The values and the table of verdicts (no targets)."""
    runs, dead, outs, wrong = (measured[k] for k in ("runs", "dead", "outs", "wrong"))
    steps = measured["steps"]
    values = {
        "runs": [r.label for r in runs],
        "deadend_errors_per_run": [len(w) for w in wrong],
        "deadend_misclassified": {r.label: w for r, w in zip(runs, wrong, strict=True)},
        "deadend_runs_all_correct": int(sum(len(w) == 0 for w in wrong)),
        "deadend_steps_total_per_run": [int(np.sum(o["steps"])) for o in outs],
        "distance_slope_steps_per_m": float(measured["slope"]),
        "distance_r_squared": float(measured["r2"]),
        "distance_undecided": int(np.sum(~np.isfinite(steps))),
        "distance_steps_mean": measured["mean"].tolist(),
        "deadend_forward_alone": measured["forward_alone"],
        "deadend_novelty_gate": measured["novelty_gate"],
    }
    table = [
        {"setup": k + 1, "scene": name, "label": lab}
        | {f"{r.label} verdict": o["verdicts"][k] for r, o in zip(runs, outs, strict=True)}
        for k, (name, lab) in enumerate(zip(dead.names, dead.labels, strict=True))
    ]
    return ExperimentResult(
        id=ID,
        title="P1 judgments on validation scenes (the tuning set; no targets)",
        values=values,
        figures=figures,
        tables={"validation dead ends and passages": table},
        notes=(
            "Validation scenes (world/validation.py), not P1's test set-ups: choices of sizes "
            "and settings are made on these numbers; the test set-ups are reported once per "
            "configuration in p1.fig10, p1.fig13, p1.fig15 and p1.fig16."
        ),
    )


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring)."""
    cfg = ValidationConfig.for_scale(ctx.scale)
    measured = measure(ctx, cfg)
    return result(cfg, measured, figures(ctx, cfg, measured))


EXPERIMENT = register(
    Experiment(
        id=ID,
        paper="p1",
        title="P1 judgments on validation scenes (the tuning set; no targets)",
        run=run,
        stages=S.training_stages,
    )
)
