"""P1 Figs. 9-10: distance estimation by a simulated forward movement (P1 §4.1).

For every distance of setups 1 (a brick standing on end, 20-85 cm) and 2 (a lying brick,
22.5-82.5 cm) of ``world/scenes/p1-distance``, each training-run combination simulates a
straight approach at 50 mm/s from the camera image (:class:`~anticipation.simulate.plans.
DistancePlan`) until an obstacle comes within 7 px of the robot's centre; the number of
prediction steps is the judged distance. P1: the mean count over six runs grows linearly with
the real distance, with a slope close to the expected one (one step per 50 mm/s x 2 s = 10 cm,
i.e. 10 steps per metre), and min and max differ by at most one step at every distance but the
farthest. Also written: the mental image strips of Fig. 9 (setup 1 at 60 cm, setup 2 at 57.5 cm)
and a GIF of the first.

Targets (issue 14), per setup: the least-squares line of the mean steps over distance has
R² ≥ 0.97 ("proportional up to a constant offset"); its slope is within ±15 % of the expected
10 steps/m ("close to the expected slope"); min and max over the training runs differ by at
most one step at every distance but the farthest.

Also measured (no target), P1 §5: "In setup 2, for larger distances, one more prediction step
was required than expected", which P1 ascribes to the lying brick looking smaller. The two
setups' distances interleave, so setup 1's mean steps are interpolated linearly at setup 2's
distances; the difference of setup 2 from it is the extra steps, averaged over the far
distances (≥ ``far_m``, :data:`~anticipation.experiments.p1._distance_fit.FAR_M`) and, for
comparison, over the near ones (:func:`~anticipation.experiments.p1._distance_fit.extra_steps`).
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
from anticipation.experiments.p1 import _judgments as J
from anticipation.experiments.p1 import _stages as S
from anticipation.experiments.p1._config import P1Config
from anticipation.experiments.p1._distance_fit import (  # noqa: F401  (p1.fig10.r_squared, ...)
    FAR_M,
    column_stats,
    extra_steps,
    r_squared,
    setup_of,
)
from anticipation.simulate.plans import DistancePlan

TITLE = "P1 Figs. 9-10: distance estimation by a simulated approach at 50 mm/s"
STAGES = S.training_stages
"""The training stages ``measure`` asks for (built ahead by ``reproduce``)."""
ID = "p1.fig10"


@dataclasses.dataclass(frozen=True)
class Fig10Config(P1Config):
    """Sizes, protocol and target thresholds of P1 Figs. 9-10.

    Attributes:
        step_cap: steps per simulation at most (``DistancePlan.max_steps``): 60 steps are 6 m at
            10 cm a step, far beyond the farthest test distance; tiny scale (15) bounds the
            smoke test's time.
        slope_tolerance: allowed relative deviation of the fitted slope from the expected one.
        min_r2: least coefficient of determination of the line of mean steps on distance.
        far_m: distances (m) from which on P1 §5's "larger distances" are counted.
        fig9_distances_m: ``(setup, distance)`` of the Fig. 9 strips.
        strip_frames: most frames per row of the Fig. 9 strip (longer ones subsampled).
    """

    step_cap: int = 60
    slope_tolerance: float = 0.15
    min_r2: float = 0.97
    far_m: float = FAR_M
    fig9_distances_m: tuple[tuple[int, float], ...] = ((1, 0.60), (2, 0.575))
    strip_frames: int = 12

    PER_SCALE = {"tiny": {"step_cap": 15}, "quick": {"step_cap": 60}, "paper": {"step_cap": 60}}


def measure(ctx: RunContext, cfg: Fig10Config) -> dict[str, Any]:
    """Simulate the approach on every distance scene for every training run and fit the lines.

    Returns:
        ``scenes``, ``runs``, ``outs`` (per run: verdicts, steps, images, sectors), ``steps``
        (runs, scenes; ``nan`` where undecided), ``setups`` (per scene), ``expected`` (steps/m),
        ``stop_px``, ``per_setup`` (setup -> distances, mean/min/max steps, fit, undecided) and
        ``extra`` (:func:`extra_steps`, ``None`` unless both setups were measured).
    """
    scenes = J.observe_group(ctx, "p1-distance")
    runs = J.training_runs(ctx)
    plan = DistancePlan(max_steps=cfg.step_cap)
    outs = J.map_plan(ctx, plan, runs, scenes, keep=True, desc=f"{ID} approach")
    steps = np.array([o["steps"] for o in outs], dtype=np.float64)  # (runs, scenes)
    undecided = np.array([[v is None for v in o["verdicts"]] for o in outs])
    steps[undecided] = np.nan
    setups = np.array([setup_of(nm) for nm in scenes.names])
    per_setup = {}
    for s in sorted(set(setups.tolist())):
        sel = np.flatnonzero(setups == s)
        order = sel[np.argsort(scenes.distances_m[sel])]
        d = scenes.distances_m[order]
        mean, lo, hi = column_stats(steps[:, order])
        ok = np.isfinite(mean)
        slope, offset = np.polyfit(d[ok], mean[ok], 1) if ok.sum() >= 2 else (np.nan, np.nan)
        per_setup[s] = {
            "order": order,
            "distance_m": d,
            "mean": mean,
            "lo": lo,
            "hi": hi,
            "fitted": int(ok.sum()),
            "slope": slope,
            "offset": offset,
            "r2": r_squared(d[ok], mean[ok]),
            "undecided": int(undecided[:, order].sum()),
        }
    extra = None
    if 1 in per_setup and 2 in per_setup:
        curves = [(per_setup[s]["distance_m"], per_setup[s]["mean"]) for s in (1, 2)]
        extra = extra_steps(*curves[0], *curves[1], far_m=cfg.far_m)
    return {
        "scenes": scenes,
        "runs": runs,
        "outs": outs,
        "steps": steps,
        "setups": setups,
        "expected": 1.0 / (plan.speed_mm_s / 1000.0 * 2.0),  # steps per metre
        "stop_px": plan.stop_px,
        "per_setup": per_setup,
        "extra": extra,
    }


def figures(ctx: RunContext, cfg: Fig10Config, measured: dict[str, Any]) -> list[Figure]:
    """P1 Fig. 10 (steps over distance) and the Fig. 9 strips and GIF."""
    from anticipation.experiments.p1._distance_figures import draw

    return draw(ctx, cfg.fig9_distances_m, cfg.strip_frames, measured)


def result(cfg: Fig10Config, measured: dict[str, Any], figures: list[Figure]) -> ExperimentResult:
    """The three targets per setup of the module docstring and the result."""
    runs, expected, scenes = measured["runs"], measured["expected"], measured["scenes"]
    n, caveat = len(runs), J.runs_caveat(runs)
    values: dict = {"runs": [tr.label for tr in runs], "expected_slope_steps_per_m": expected}
    targets, table = [], []
    for s, m in measured["per_setup"].items():
        d, mean, lo, hi = m["distance_m"], m["mean"], m["lo"], m["hi"]
        slope, offset, r2 = m["slope"], m["offset"], m["r2"]
        spread = hi - lo  # nan where every run hit the step cap: not within one step
        within_one = bool(np.all(spread[:-1] <= 1)) if len(spread) > 1 else True
        largest = float(np.max(spread[:-1])) if len(spread) > 1 else 0.0
        values[f"setup{s}"] = {
            "distance_m": d.tolist(),
            "steps_mean": mean.tolist(),
            "steps_min": lo.tolist(),
            "steps_max": hi.tolist(),
            "undecided": m["undecided"],
            "slope_steps_per_m": float(slope),
            "offset_steps": float(offset),
            "r_squared": float(r2),
        }
        for k, i in enumerate(m["order"]):
            table.append(
                {
                    "setup": s,
                    "distance_m": float(d[k]),
                    "steps_mean": float(mean[k]),
                    "steps_min": float(lo[k]),
                    "steps_max": float(hi[k]),
                    "expected_steps_from_offset": float(offset + expected * d[k]),
                    "scene": scenes.names[i],
                }
            )
        rel = abs(slope / expected - 1) if np.isfinite(slope) else np.inf
        targets += [
            Target(
                f"setup {s}: the least-squares line of mean steps over distance has "
                f"R² >= {cfg.min_r2}",
                measured={"r_squared": round(float(r2), 4), "distances fitted": m["fitted"]},
                meets=bool(np.isfinite(r2) and r2 >= cfg.min_r2),
                paper="proportional up to a constant offset",
                caveat=caveat,
            ),
            Target(
                f"setup {s}: that line's slope within ±{cfg.slope_tolerance:.0%} of the expected "
                f"{expected:g} steps/m",
                measured={
                    "slope steps/m": round(float(slope), 3),
                    "deviation": round(float(rel), 4) if np.isfinite(rel) else None,
                },
                meets=bool(rel <= cfg.slope_tolerance),
                paper="close to the expected slope",
                caveat=caveat,
            ),
            Target(
                f"setup {s}: min and max steps over training runs within one step at every "
                "distance but the farthest",
                measured=(
                    f"largest spread {largest:g} steps"
                    if np.isfinite(largest)
                    else "no run reached the obstacle at some distance"
                ),
                meets=within_one and n > 1,
                paper="within one step",
                basis="paper",
                caveat=caveat,
            ),
        ]
    if measured["extra"] is not None:
        values["setup2_extra_steps"] = measured["extra"]
    notes = (
        f"{n} training-run combination(s) at scale {cfg.scale} (P1: six); with a single run "
        "the min/max target cannot be tested and is reported as not met. "
        f"Stop: front sector <= {measured['stop_px']:g} px; step cap {cfg.step_cap} (a capped "
        "simulation is left out of the mean and counted in 'undecided'). "
        f"setup2_extra_steps: setup 2's mean steps minus setup 1's interpolated at the same "
        f"distance, averaged over distances >= {cfg.far_m:g} m ('far') and below ('near'); "
        "P1 §5: one more step than expected at larger distances."
    )
    return ExperimentResult(
        id=ID,
        title=TITLE,
        values=values,
        paper={
            "expected_slope_steps_per_m": expected,
            "setup2_extra_steps": {"far": 1, "near": 0},
        },
        targets=targets,
        figures=figures,
        tables={"prediction steps per distance": table},
        notes=notes,
    )


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring)."""
    cfg = Fig10Config.for_scale(ctx.scale)
    measured = measure(ctx, cfg)
    return result(cfg, measured, figures(ctx, cfg, measured))


EXPERIMENT = register(Experiment(ID, "p1", TITLE, run, STAGES))
