"""P2 Fig. 10: error accumulation along the chain of forward models (P2 §3.1, Appendix A).

From the first image of each ``p2-test`` series the chain is run with the series' own commands;
after ``n`` links its output is compared with the real image after ``n`` intervals. Plotted: the
mean squared error per sector, ``⟨Σ_i (o_i − r_i)²⟩ / 10`` (px²), against ``n``, the linear fit
over ``n = 2 … 6`` (P2's solid line) and the appendix's prediction ``⟨E²⟩ = n d σ²`` (per
sector: ``n σ²``, with ``σ²`` the one-link error). Targets (issue 5, paper scale): below
2.4 px² for every ``n ≤ 7`` and growing roughly linearly over 2 … 6, here: a positive slope
with R² ≥ 0.9.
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
from anticipation.experiments.p2 import _pipeline as P

ID = "p2.fig10"
PAPER_BOUND_PX2 = 2.4
"""P2: "The mean squared error was below 2.4 pixels squared for all tested chain lengths"."""
MIN_R2 = 0.9
"""R² of the linear fit over n = 2 … 6 required for "roughly linear"."""


@dataclasses.dataclass(frozen=True)
class Fig10Config(P.P2Config):
    """Fig. 10's config: P2's shared sizes (the sector model's epochs)."""


def mse_by_length(errors: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(n [K], mean squared error per sector [K], standard error [K])`` over the series."""
    longest = max(len(e) for e in errors)
    ns, mse, sem = [], [], []
    for n in range(1, longest + 1):
        per_series = np.array([e[n - 1].mean() for e in errors if len(e) >= n])
        ns.append(n)
        mse.append(float(per_series.mean()))
        sem.append(
            float(per_series.std(ddof=1) / np.sqrt(per_series.size)) if per_series.size > 1 else 0.0
        )
    return np.array(ns), np.array(mse), np.array(sem)


def measure(ctx: RunContext, cfg: Fig10Config) -> dict[str, Any]:
    """The chain's error per length over the p2-test series, its fit over 2 … 6, σ²."""
    model = P.model(ctx, cfg)
    series = P.series_of(P.load(ctx, "p2-test"))
    ns, mse, sem = mse_by_length(P.chain_errors(model, series))
    sel = (ns >= 2) & (ns <= 6)
    sigma2 = float(mse[0])
    return {
        "n_series": len(series),
        "ns": ns,
        "mse": mse,
        "sem": sem,
        "fit": P.linear_fit(ns[sel], mse[sel]),
        "sigma2": sigma2,
        "theory": ns * sigma2,
    }


def figures(ctx: RunContext, cfg: Fig10Config, measured: dict[str, Any]) -> list[Figure]:
    """The errors, the fit over 2 … 6, the appendix's line and the paper's bound."""
    ns, mse, sem, theory = measured["ns"], measured["mse"], measured["sem"], measured["theory"]
    slope, intercept, r2 = measured["fit"]
    sel = (ns >= 2) & (ns <= 6)
    plt = P.pyplot()
    fig, ax = plt.subplots(figsize=(5, 3.6))
    ax.errorbar(ns, mse, yerr=sem, fmt="o", capsize=3, label="chain of MLPs (this run)")
    ax.plot(ns[sel], slope * ns[sel] + intercept, "-", label=f"linear fit 2–6 (R²={r2:.2f})")
    ax.plot(ns, theory, ":", label="appendix: n·σ² (σ² = one-link error)")
    ax.axhline(PAPER_BOUND_PX2, color="grey", lw=0.8, ls="--", label="paper's bound 2.4 px²")
    ax.set_xlabel("chain length n (links)")
    ax.set_ylabel("mean squared error per sector (px²)")
    ax.set_title(f"P2 Fig. 10 ({cfg.scale} scale, {measured['n_series']} series)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    rel = ctx.save_figure(fig, "p2_fig10.png", dpi=120)
    return [
        Figure(
            rel,
            "P2 Fig. 10: the paper's error stays below 2.4 px² and grows linearly from n = 2 "
            "to 6, more slowly than the appendix's n·σ²; this run's errors (± standard "
            "error over series), its fit over 2–6 and the appendix's line.",
        )
    ]


def result(cfg: Fig10Config, measured: dict[str, Any], figures: list[Figure]) -> ExperimentResult:
    """The bound and linearity targets, and the result."""
    ns, mse, sigma2 = measured["ns"], measured["mse"], measured["sigma2"]
    slope, intercept, r2 = measured["fit"]
    upto7 = mse[ns <= 7]
    targets = [
        Target(
            "mean squared error per sector < 2.4 px² for every chain length n ≤ 7",
            float(upto7.max()),
            bool(upto7.max() < PAPER_BOUND_PX2),
            paper="< 2.4",
            basis="paper",
        ),
        Target(
            f"error grows roughly linearly over n = 2…6 (slope > 0 and R² ≥ {MIN_R2})",
            {"slope_px2_per_link": slope, "r2": r2},
            bool(slope > 0 and r2 >= MIN_R2),
            paper="linear (solid line of Fig. 10)",
        ),
    ]
    return ExperimentResult(
        id=ID,
        title="P2 Fig. 10: mean squared error per sector vs chain length",
        values={
            "n_series": measured["n_series"],
            "chain_length": ns.tolist(),
            "mse_per_sector_px2": mse.tolist(),
            "sem_px2": measured["sem"].tolist(),
            "fit_2_6": {"slope": slope, "intercept": intercept, "r2": r2},
            "one_link_sigma2_px2": sigma2,
            "appendix_prediction_px2": measured["theory"].tolist(),
            "slope_over_sigma2": slope / sigma2 if sigma2 > 0 else None,
        },
        paper={"n_series": 138, "max_mse_per_sector_px2": "< 2.4", "slope": "below σ²"},
        targets=targets,
        figures=figures,
        notes=P.scale_note(cfg)
        + " Each series is simulated from its first kept image with its own commands (as the "
        "robot commanded them).",
    )


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring): measure, draw, judge."""
    cfg = Fig10Config.for_scale(ctx.scale)
    measured = measure(ctx, cfg)
    return result(cfg, measured, figures(ctx, cfg, measured))


EXPERIMENT = register(
    Experiment(
        id=ID,
        paper="p2",
        title="P2 Fig. 10: error accumulation in the chain",
        run=run,
        stages=functools.partial(P.stages, need=("model", "p2-test")),
    )
)
