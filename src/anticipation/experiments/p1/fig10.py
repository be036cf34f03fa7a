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
distances (≥ :data:`FAR_M`) and, for comparison, over the near ones.
"""

from __future__ import annotations

import re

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
from anticipation.simulate.plans import DistancePlan

ID = "p1.fig10"
FIG9_DISTANCES_M = {1: 0.60, 2: 0.575}
SLOPE_TOLERANCE = 0.15
"""Allowed relative deviation of the fitted slope from the expected one (issue 14)."""
MIN_R2 = 0.97
"""Least coefficient of determination of the linear fit of mean steps on distance (issue 14)."""
FAR_M = 0.60
"""Distances (m) from which on P1 §5's "larger distances" are counted (the upper half of both
setups' ranges, 20-85 cm and 22.5-82.5 cm)."""
STEP_CAP = {"tiny": 15, "quick": 60, "paper": 60}
"""Step cap per simulation (``DistancePlan.max_steps``): 60 steps are 6 m at 10 cm a step, far
beyond the farthest test distance; tiny scale bounds the smoke test's time."""
STRIP_FRAMES = 12
"""Most frames per row of the Fig. 9 strip (longer simulations are shown subsampled)."""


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


def r_squared(x: np.ndarray, y: np.ndarray) -> float:
    """R² of the least-squares line of ``y`` on ``x``.

    ``nan`` for fewer than 3 points or a constant ``y`` (no line can be tested then).
    """
    if len(x) < 3 or np.std(y) == 0:
        return float("nan")
    slope, offset = np.polyfit(x, y, 1)
    res = y - (offset + slope * x)
    return float(1.0 - np.sum(res**2) / np.sum((y - y.mean()) ** 2))


def extra_steps(
    d1: np.ndarray, m1: np.ndarray, d2: np.ndarray, m2: np.ndarray, far_m: float = FAR_M
) -> dict:
    """Setup 2's mean steps minus setup 1's interpolated at setup 2's distances (P1 §5).

    Args:
        d1: setup 1's distances (m, increasing).
        m1: setup 1's mean steps per distance (``nan``: every run capped).
        d2: setup 2's distances (m).
        m2: setup 2's mean steps per distance.
        far_m: distances from which on "far" is counted.

    Returns:
        ``{"far": mean difference at d ≥ far_m, "near": at d < far_m, "per_distance":
        [[d, difference], ...]}``; only setup-2 distances inside setup 1's range with finite
        values on both sides count; a mean over nothing is ``nan``.

    Example:
        >>> d = np.array([0.2, 0.4, 0.6, 0.8])
        >>> extra_steps(d, 10 * d, d[1:] - 0.1, 10 * (d[1:] - 0.1) + [0, 0, 1])["far"]
        1.0
    """
    ok1 = np.isfinite(m1)
    rows = []
    if ok1.any():
        lo, hi = d1[ok1].min(), d1[ok1].max()
        rows = [
            [float(d), float(m - np.interp(d, d1[ok1], m1[ok1]))]
            for d, m in zip(d2, m2, strict=True)
            if lo <= d <= hi and np.isfinite(m)
        ]

    def mean(sel: list) -> float:
        return float(np.mean(sel)) if sel else float("nan")

    return {
        "far": mean([v for d, v in rows if d >= far_m]),
        "near": mean([v for d, v in rows if d < far_m]),
        "per_distance": rows,
    }


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring)."""
    scenes = J.observe_group(ctx, "p1-distance")
    runs = J.training_runs(ctx)
    caveat = J.runs_caveat(runs)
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
    fit, curves = {}, {}
    for s in sorted(set(setups.tolist())):
        sel = np.flatnonzero(setups == s)
        order = sel[np.argsort(scenes.distances_m[sel])]
        d = scenes.distances_m[order]
        st = steps[:, order]
        mean, lo, hi = column_stats(st)
        ok = np.isfinite(mean)
        slope, offset = np.polyfit(d[ok], mean[ok], 1) if ok.sum() >= 2 else (np.nan, np.nan)
        r2 = r_squared(d[ok], mean[ok])
        spread = hi - lo  # nan where every run hit the step cap: not within one step
        within_one = bool(np.all(spread[:-1] <= 1)) if len(spread) > 1 else True
        largest = float(np.max(spread[:-1])) if len(spread) > 1 else 0.0
        fit[s] = (slope, offset)
        curves[s] = (d, mean)
        values[f"setup{s}"] = {
            "distance_m": d.tolist(),
            "steps_mean": mean.tolist(),
            "steps_min": lo.tolist(),
            "steps_max": hi.tolist(),
            "undecided": int(undecided[:, order].sum()),
            "slope_steps_per_m": float(slope),
            "offset_steps": float(offset),
            "r_squared": float(r2),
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
                f"setup {s}: the least-squares line of mean steps over distance has R² >= {MIN_R2}",
                measured={"r_squared": round(float(r2), 4), "distances fitted": int(ok.sum())},
                meets=bool(np.isfinite(r2) and r2 >= MIN_R2),
                paper="proportional up to a constant offset",
                caveat=caveat,
            ),
            Target(
                f"setup {s}: that line's slope within ±{SLOPE_TOLERANCE:.0%} of the expected "
                f"{expected:g} steps/m",
                measured={
                    "slope steps/m": round(float(slope), 3),
                    "deviation": round(float(rel), 4) if np.isfinite(rel) else None,
                },
                meets=bool(rel <= SLOPE_TOLERANCE),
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
    if 1 in curves and 2 in curves:
        values["setup2_extra_steps"] = extra_steps(*curves[1], *curves[2])
    figures = _figures(ctx, scenes, setups, steps, fit, expected, runs, outs)
    notes = (
        f"{n} training-run combination(s) at scale {ctx.scale} (P1: six); with a single run "
        "the min/max target cannot be tested and is reported as not met. "
        f"Stop: front sector <= {plan.stop_px:g} px; step cap {plan.max_steps} (a capped "
        "simulation is left out of the mean and counted in 'undecided'). "
        f"setup2_extra_steps: setup 2's mean steps minus setup 1's interpolated at the same "
        f"distance, averaged over distances >= {FAR_M:g} m ('far') and below ('near'); P1 §5: "
        "one more step than expected at larger distances."
    )
    return ExperimentResult(
        id=ID,
        title="P1 Figs. 9-10: distance estimation by a simulated approach at 50 mm/s",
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
