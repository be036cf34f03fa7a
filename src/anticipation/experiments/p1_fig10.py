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
"""

from __future__ import annotations

import re

import numpy as np

from anticipation.experiments import _p1_judgments as J
from anticipation.experiments.base import (
    Experiment,
    ExperimentResult,
    Figure,
    RunContext,
    Target,
    register,
)
from anticipation.simulate.plans import DistancePlan

ID = "p1.fig10"
FIG9_DISTANCES_M = {1: 0.60, 2: 0.575}
SLOPE_TOLERANCE = 0.25
"""Allowed relative deviation of the fitted slope from the expected one ("close", P1 §4.1)."""
STEP_CAP = {"tiny": 15, "quick": 60, "paper": 60}
"""Step cap per simulation (``DistancePlan.max_steps``): 60 steps are 6 m at 10 cm a step, far
beyond the farthest test distance; tiny scale bounds the smoke test's time."""
STRIP_FRAMES = 12
"""Most frames per row of the Fig. 9 strip (longer simulations are shown subsampled)."""
MIN_CORRELATION = 0.95
"""Pearson correlation of mean steps with real distance required for "linear"."""


def setup_of(name: str) -> int:
    """The setup number (1 or 2) in a distance scene's name, e.g. ``p1-distance-setup2-57.5cm``."""
    m = re.search(r"setup(\d+)", name)
    return int(m.group(1)) if m else 0


def column_stats(steps: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean, min and max of ``steps`` (runs, distances) over runs, ignoring ``nan`` (capped).

    A column without any finite value gives ``nan`` for all three (without numpy's warnings).
    """
    finite = np.isfinite(steps)
    count = finite.sum(axis=0)
    mean = np.where(finite, steps, 0.0).sum(axis=0) / np.maximum(count, 1)
    lo = np.where(finite, steps, np.inf).min(axis=0)
    hi = np.where(finite, steps, -np.inf).max(axis=0)
    none = count == 0
    return (np.where(none, np.nan, mean), np.where(none, np.nan, lo), np.where(none, np.nan, hi))


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring)."""
    scenes = J.observe_group(ctx, "p1-distance")
    runs = J.training_runs(ctx)
    plan = DistancePlan(max_steps=STEP_CAP[ctx.scale])
    n = len(runs)
    outs = J.map_plan(ctx, plan, runs, scenes, keep=True, desc=f"{ID} approach")
    steps = np.array([o["steps"] for o in outs], dtype=np.float64)  # (runs, scenes)
    undecided = np.array([[v is None for v in o["verdicts"]] for o in outs])
    steps[undecided] = np.nan
    expected = 1.0 / (plan.speed_mm_s / 1000.0 * 2.0)  # steps per metre
    setups = np.array([setup_of(nm) for nm in scenes.names])
    values: dict = {"runs": [tr.label for tr in runs], "expected_slope_steps_per_m": expected}
    targets, table = [], []
    fit = {}
    for s in sorted(set(setups.tolist())):
        sel = np.flatnonzero(setups == s)
        order = sel[np.argsort(scenes.distances_m[sel])]
        d = scenes.distances_m[order]
        st = steps[:, order]
        mean, lo, hi = column_stats(st)
        ok = np.isfinite(mean)
        slope, offset = np.polyfit(d[ok], mean[ok], 1) if ok.sum() >= 2 else (np.nan, np.nan)
        r = np.corrcoef(d[ok], mean[ok])[0, 1] if ok.sum() >= 3 and np.std(mean[ok]) > 0 else 0.0
        spread = hi - lo  # nan where every run hit the step cap: not within one step
        within_one = bool(np.all(spread[:-1] <= 1)) if len(spread) > 1 else True
        largest = float(np.max(spread[:-1])) if len(spread) > 1 else 0.0
        fit[s] = (slope, offset)
        values[f"setup{s}"] = {
            "distance_m": d.tolist(),
            "steps_mean": mean.tolist(),
            "steps_min": lo.tolist(),
            "steps_max": hi.tolist(),
            "undecided": int(undecided[:, order].sum()),
            "slope_steps_per_m": float(slope),
            "offset_steps": float(offset),
            "correlation": float(r),
        }
        for k, i in enumerate(order):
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
                f"setup {s}: mean steps linear in distance (correlation >= {MIN_CORRELATION}) "
                f"with a slope within ±{SLOPE_TOLERANCE:.0%} of the expected {expected:g} steps/m",
                measured={"slope": round(float(slope), 3), "correlation": round(float(r), 4)},
                meets=bool(r >= MIN_CORRELATION and rel <= SLOPE_TOLERANCE),
                paper="linear, slope close to the expected",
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
            ),
        ]
    figures = _figures(ctx, scenes, setups, steps, fit, expected, runs, outs)
    notes = (
        f"{n} training-run combination(s) at scale {ctx.scale} (P1: six); with a single run "
        "the min/max target cannot be tested and is reported as not met. "
        f"Stop: front sector <= {plan.stop_px:g} px; step cap {plan.max_steps} (a capped "
        "simulation is left out of the mean and counted in 'undecided')."
    )
    return ExperimentResult(
        id=ID,
        title="P1 Figs. 9-10: distance estimation by a simulated approach at 50 mm/s",
        values=values,
        paper={"expected_slope_steps_per_m": expected},
        targets=targets,
        figures=figures,
        tables={"prediction steps per distance": table},
        notes=notes,
    )


def _figures(ctx, scenes, setups, steps, fit, expected, runs, outs) -> list[Figure]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(8, 3.2), sharey=True)
    for ax, s in zip(axes, (1, 2), strict=True):
        sel = np.flatnonzero(setups == s)
        if len(sel) == 0:
            continue
        order = sel[np.argsort(scenes.distances_m[sel])]
        d = scenes.distances_m[order] * 100
        mean, lo, hi = column_stats(steps[:, order])
        ax.errorbar(
            d,
            mean,
            yerr=[mean - lo, hi - mean],
            fmt="o",
            ms=3,
            capsize=2,
            label=f"mean, min/max over {len(runs)} run(s)",
        )
        slope, offset = fit[s]
        xs = np.array([d.min(), d.max()])
        ax.plot(xs, offset + expected * xs / 100, ":", color="k", label="expected slope (50 mm/s)")
        ax.set_title(f"setup {s}")
        ax.set_xlabel("real distance (cm)")
        ax.legend(fontsize=7)
    axes[0].set_ylabel("prediction steps")
    fig.tight_layout()
    rel = ctx.save_figure(fig, "p1_fig10_distance.png", dpi=110)
    figs = [
        Figure(
            rel,
            "P1 Fig. 10: prediction steps to reach the obstacle versus its real distance; "
            "P1 found the mean linear with nearly the expected slope (dotted, drawn through the "
            "fitted offset) and one extra step for the far lying brick of setup 2. This run: "
            + "; ".join(
                f"setup {s}: slope {fit[s][0]:.1f} steps/m (expected {expected:g})" for s in fit
            )
            + ".",
        )
    ]
    rows, titles, frames = [], [], None
    for s, dist in FIG9_DISTANCES_M.items():
        sel = np.flatnonzero(setups == s)
        if len(sel) == 0:
            continue
        i = sel[np.argmin(np.abs(scenes.distances_m[sel] - dist))]
        seq, sec = outs[0]["images"][i], outs[0]["sectors"][i]
        row = [J.annotate(im, scenes.center, x) for im, x in zip(seq, sec, strict=True)]
        rows.append([row[j] for j in J.pick_frames(len(row), STRIP_FRAMES)])
        titles.append(f"setup {s}, {scenes.distances_m[i] * 100:g} cm")
        frames = row if frames is None else frames
    if rows:
        strip, rel_strip = ctx.figure_path("p1_fig9_approach.png")
        J.save_strip(strip, rows, titles)
        gif, rel_gif = ctx.figure_path("p1_fig9_approach.gif")
        J.save_gif(gif, frames)
        figs += [
            Figure(
                rel_strip,
                "P1 Fig. 9: mental images of the simulated approach (setup 1 at 60 cm, setup 2 "
                f"at 57.5 cm; training run {runs[0].label}); the simulation stops when the "
                "front sector's distance (red) reaches 7 px from the robot centre (green).",
            ),
            Figure(rel_gif, f"P1 Fig. 9 as an animation: {titles[0]}."),
        ]
    return figs


EXPERIMENT = register(
    Experiment(
        id=ID,
        paper="p1",
        title="P1 Figs. 9-10: distance estimation by a simulated approach at 50 mm/s",
        run=run,
    )
)
