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

from pathlib import Path

import numpy as np

from anticipation.experiments.base import (
    Experiment,
    ExperimentResult,
    RunContext,
    register,
    stable_hash,
)
from anticipation.experiments.p1 import _judgments as J
from anticipation.simulate.plans import AvoidancePlan, DistancePlan

ID = "p1.validation"
STEP_CAP = {"tiny": 20, "quick": 200, "paper": 200}


def observe_scenes(ctx: RunContext, group: str, scenes: list) -> J.SceneImages:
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
    return J.SceneImages(
        names=[s.name for s in scenes],
        images=data["images"],
        labels=[s.label for s in scenes],
        distances_m=np.array([np.nan if s.distance_m is None else s.distance_m for s in scenes]),
        center=(float(data["center"][0]), float(data["center"][1])),
    )


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring)."""
    from anticipation.world.validation import validation_deadends, validation_distances

    runs = J.training_runs(ctx)
    dead = observe_scenes(ctx, "deadends", validation_deadends())
    outs = J.map_plan(
        ctx, AvoidancePlan(max_steps=STEP_CAP[ctx.scale]), runs, dead, False, f"{ID} avoidance"
    )
    wrong = [
        [
            k + 1
            for k, (v, lab) in enumerate(zip(o["verdicts"], dead.labels, strict=True))
            if v != lab
        ]
        for o in outs
    ]
    dist = observe_scenes(ctx, "distances", validation_distances())
    douts = J.map_plan(ctx, DistancePlan(max_steps=60), runs, dist, False, f"{ID} approach")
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
    values = {
        "runs": [r.label for r in runs],
        "deadend_errors_per_run": [len(w) for w in wrong],
        "deadend_misclassified": {r.label: w for r, w in zip(runs, wrong, strict=True)},
        "deadend_runs_all_correct": int(sum(len(w) == 0 for w in wrong)),
        "deadend_steps_total_per_run": [int(np.sum(o["steps"])) for o in outs],
        "distance_slope_steps_per_m": float(slope),
        "distance_r_squared": float(r2),
        "distance_undecided": int(np.sum(~np.isfinite(steps))),
        "distance_steps_mean": mean.tolist(),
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
        tables={"validation dead ends and passages": table},
        notes=(
            "Validation scenes (world/validation.py), not P1's test set-ups: choices of sizes "
            "and settings are made on these numbers; the test set-ups are reported once per "
            "configuration in p1.fig10, p1.fig13, p1.fig15 and p1.fig16."
        ),
    )


EXPERIMENT = register(
    Experiment(
        id=ID,
        paper="p1",
        title="P1 judgments on validation scenes (the tuning set; no targets)",
        run=run,
    )
)
