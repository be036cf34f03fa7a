"""P2 Fig. 9: how far the test series wander from their start (P2 §2.3, §3.1).

For each ``p2-test`` series (a random walk of 2 s intervals with a new random command in every
interval), the mean squared distance of the sector values after ``k`` intervals from the
series' first image, per sector: ``⟨Σ_i (x_k,i − x_0,i)²⟩ / 10`` in px², for ``k = 1 … 7``. P2:
the curve grows faster than linearly overall (successive commands are slightly dependent, and
the circle bounds the walk), roughly linearly from 1 to 6 (the dashed line). P2 gives the
figure but no numbers; this experiment has no target.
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
    register,
)
from anticipation.experiments.p2 import _pipeline as P

ID = "p2.fig9"


@dataclasses.dataclass(frozen=True)
class Fig9Config(P.P2Config):
    """Fig. 9's config: P2's shared sizes (Fig. 9 reads the p2-test dataset only)."""


def wander(series: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """Mean squared distance per sector from the start after ``k`` intervals.

    Returns:
        ``(k [K], msd [K])`` for ``k = 1 … K``, K the longest series; each mean over the series
        at least ``k`` long.
    """
    longest = max(len(c) for _, c in series)
    ks, msd = [], []
    for k in range(1, longest + 1):
        d = [np.mean((f[k] - f[0]) ** 2) for f, c in series if len(c) >= k]
        ks.append(k)
        msd.append(float(np.mean(d)))
    return np.array(ks), np.array(msd)


def plot(ks: np.ndarray, msd: np.ndarray, fit: tuple[float, float, float], title: str) -> Any:
    """The figure: the curve ``msd`` over ``ks`` and the linear ``fit`` over k = 1 … 6.

    Args:
        ks: intervals ``k`` [K].
        msd: mean squared distance per sector [K], px².
        fit: ``(slope, intercept, r2)`` of the fit over 1 … 6.
        title: the axes' title.

    Returns:
        The Matplotlib figure (5 × 3.6 in; every label inside it).
    """
    slope, intercept, r2 = fit
    sel = (ks >= 1) & (ks <= 6)
    plt = P.pyplot()
    fig, ax = plt.subplots(figsize=(5, 3.6))
    ax.plot(ks, msd, "o-", label="this run")
    ax.plot(ks[sel], slope * ks[sel] + intercept, "--", label=f"linear fit 1–6 (R²={r2:.2f})")
    ax.set_xlabel("interval k")
    # two lines: on one, the label was taller than the 3.6 in figure and clipped at both ends
    ax.set_ylabel("mean squared distance from\nthe start, per sector (px²)")
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    return fig


def measure(ctx: RunContext, cfg: Fig9Config) -> dict[str, Any]:
    """The mean squared distance from the start per interval, and its fit over 1 … 6."""
    series = P.series_of(P.load(ctx, "p2-test"))
    ks, msd = wander(series)
    sel = (ks >= 1) & (ks <= 6)
    return {"n_series": len(series), "ks": ks, "msd": msd, "fit": P.linear_fit(ks[sel], msd[sel])}


def figures(ctx: RunContext, cfg: Fig9Config, measured: dict[str, Any]) -> list[Figure]:
    """The curve and its linear fit (:func:`plot`)."""
    title = f"P2 Fig. 9 ({cfg.scale} scale, {measured['n_series']} series)"
    fig = plot(measured["ks"], measured["msd"], measured["fit"], title)
    rel = ctx.save_figure(fig, "p2_fig9.png", dpi=120)
    return [
        Figure(
            rel,
            "P2 Fig. 9: the paper's curve grows faster than linearly and roughly linearly "
            "from interval 1 to 6 (dashed); this run's curve and its linear fit over 1–6.",
        )
    ]


def result(cfg: Fig9Config, measured: dict[str, Any], figures: list[Figure]) -> ExperimentResult:
    """The result (no target: P2 gives the figure only)."""
    slope, intercept, r2 = measured["fit"]
    return ExperimentResult(
        id=ID,
        title="P2 Fig. 9: mean squared distance of the sector values from the series' start",
        values={
            "n_series": measured["n_series"],
            "interval": measured["ks"].tolist(),
            "mean_squared_distance_px2": measured["msd"].tolist(),
            "fit_1_6": {"slope": slope, "intercept": intercept, "r2": r2},
        },
        paper={"n_series": 138, "shape": "faster than linear; roughly linear from 1 to 6"},
        figures=figures,
        notes=P.scale_note(cfg) + " Distances are per sector (the sum over the 10 sectors / 10).",
    )


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring): measure, draw, report."""
    cfg = Fig9Config.for_scale(ctx.scale)
    measured = measure(ctx, cfg)
    return result(cfg, measured, figures(ctx, cfg, measured))


EXPERIMENT = register(
    Experiment(
        id=ID,
        paper="p2",
        title="P2 Fig. 9: wander of the test series",
        run=run,
        stages=functools.partial(P.stages, need=("p2-test",)),
    )
)
