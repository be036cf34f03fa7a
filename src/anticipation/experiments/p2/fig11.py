"""P2 Fig. 11: the forward model shrinks small deviations from valid inputs (P2 §3.1, §4).

For every input of the ``p2-test`` patterns, ``100`` deviations ``e`` with random direction in
the 10-D sector space and magnitude uniform in [0.02, 2] px, each with a random command from the
training set's velocity grid, give ``|f(x0 + e) − f(x0)|`` against ``|e|``; the slope of a
linear fit is P2's ``s`` (0.47: the network halves deviations from the data manifold). Also the
share of chain steps along the test series whose squared error (summed over the sectors)
decreased from one link to the next (P2 §4: 45 %, far more than a random walk in 10-D would
give). P2 gives no target for these; the issue lists the paper's values beside them.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import numpy as np

from anticipation._seeding import resolve_rng
from anticipation.experiments.base import (
    Experiment,
    ExperimentResult,
    Figure,
    RunContext,
    register,
)
from anticipation.experiments.p2 import _pipeline as P

ID = "p2.fig11"
PAPER_SLOPE = 0.47
PAPER_DECREASE_SHARE = 0.45
MAGNITUDE_PX = (0.02, 2.0)
"""Range of the deviation magnitudes (P2 §3.1)."""


@dataclasses.dataclass(frozen=True)
class Fig11Config(P.P2Config):
    """Fig. 11's config: P2's shared sizes (``fig11_deviations`` per input) and the magnitudes.

    Attributes:
        magnitude_px: range of the deviation magnitudes, default P2's (0.02, 2) px.
    """

    magnitude_px: tuple[float, float] = MAGNITUDE_PX


def velocity_grid() -> np.ndarray:
    """P2's training velocities: (v_L, v_R) in −60 … 60 mm/s, steps of 20, without (0, 0)."""
    v = np.arange(-60.0, 61.0, 20.0)
    grid = np.array([(a, b) for a in v for b in v if (a, b) != (0.0, 0.0)])
    return grid


def deviation_response(
    model, inputs: np.ndarray, per_input: int, rng, magnitude_px: tuple[float, float] = MAGNITUDE_PX
) -> tuple[np.ndarray, np.ndarray]:
    """``(|e| [M], |f(x0+e) − f(x0)| [M])`` for ``per_input`` deviations of each input (px).

    Magnitudes are uniform in ``magnitude_px``, directions uniform on the 10-D sphere, commands
    drawn from :func:`velocity_grid`.
    """
    rng = resolve_rng(rng)
    x0 = np.repeat(inputs, per_input, axis=0)
    direction = rng.standard_normal(x0.shape)
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    mag = rng.uniform(*magnitude_px, size=x0.shape[0])
    grid = velocity_grid()
    cmd = grid[rng.integers(0, len(grid), size=x0.shape[0])]
    delta = model.predict(x0 + direction * mag[:, None], cmd) - model.predict(x0, cmd)
    return mag, np.linalg.norm(delta, axis=1)


def decrease_share(errors: list[np.ndarray]) -> float:
    """Share of steps n−1 → n (n ≥ 2) whose summed squared error decreased."""
    down = total = 0
    for e in errors:
        tot = e.sum(axis=1)
        down += int((tot[1:] < tot[:-1]).sum())
        total += max(len(tot) - 1, 0)
    return down / total if total else float("nan")


def measure(ctx: RunContext, cfg: Fig11Config) -> dict[str, Any]:
    """The deviation responses, their fit, and the share of decreasing chain errors."""
    model = P.model(ctx, cfg)
    ds = P.load(ctx, "p2-test")
    series = P.series_of(ds)
    inputs = np.asarray(ds.frames[ds.src], dtype=np.float64)
    rng = np.random.default_rng([ctx.seed, 11])
    mag, resp = deviation_response(model, inputs, cfg.fig11_deviations, rng, cfg.magnitude_px)
    return {
        "n_inputs": int(inputs.shape[0]),
        "mag": mag,
        "resp": resp,
        "fit": P.linear_fit(mag, resp),
        "slope0": float((mag * resp).sum() / (mag * mag).sum()),
        "share": decrease_share(P.chain_errors(model, series)),
    }


def figures(ctx: RunContext, cfg: Fig11Config, measured: dict[str, Any]) -> list[Figure]:
    """A sample of the deviations, their binned means and the fit."""
    mag, resp = measured["mag"], measured["resp"]
    slope, intercept, _ = measured["fit"]
    plt = P.pyplot()
    fig, ax = plt.subplots(figsize=(5, 3.6))
    show = np.random.default_rng(0).permutation(mag.size)[:3000]
    ax.plot(mag[show], resp[show], ".", ms=2, alpha=0.3, label="single deviations")
    edges = np.linspace(*cfg.magnitude_px, 11)
    centres = 0.5 * (edges[1:] + edges[:-1])
    which = np.digitize(mag, edges[1:-1])
    means = [resp[which == i].mean() if np.any(which == i) else np.nan for i in range(10)]
    ax.plot(centres, means, "ko", label="binned mean")
    xs = np.array(cfg.magnitude_px)
    ax.plot(xs, slope * xs + intercept, "r-", label=f"fit s = {slope:.2f} (paper 0.47)")
    ax.plot(xs, xs, "k:", lw=0.8, label="no change (s = 1)")
    ax.set_xlabel("|e|, input deviation (px)")
    ax.set_ylabel("|f(x0+e) − f(x0)| (px)")
    ax.set_title(f"P2 Fig. 11 ({cfg.scale} scale)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    rel = ctx.save_figure(fig, "p2_fig11.png", dpi=120)
    return [
        Figure(
            rel,
            "P2 Fig. 11: the paper's mean output change grows with slope s = 0.47 in the "
            "input deviation; this run's deviations, binned means and linear fit.",
        )
    ]


def result(cfg: Fig11Config, measured: dict[str, Any], figures: list[Figure]) -> ExperimentResult:
    """The result (no target: P2 gives the values, the issue lists them beside ours)."""
    slope, intercept, r2 = measured["fit"]
    return ExperimentResult(
        id=ID,
        title="P2 Fig. 11: response of the forward model to small input deviations",
        values={
            "n_inputs": measured["n_inputs"],
            "deviations_per_input": cfg.fig11_deviations,
            "slope": slope,
            "intercept_px": intercept,
            "r2": r2,
            "slope_through_origin": measured["slope0"],
            "decreasing_error_share": measured["share"],
        },
        paper={"slope": PAPER_SLOPE, "decreasing_error_share": PAPER_DECREASE_SHARE},
        figures=figures,
        notes=P.scale_note(cfg)
        + " Deviation directions are uniform on the 10-D sphere; commands are drawn from the "
        "training velocity grid. The decreasing-error share counts chain steps n−1 → n, "
        "n ≥ 2, along the test series.",
    )


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring): measure, draw, report."""
    cfg = Fig11Config.for_scale(ctx.scale)
    measured = measure(ctx, cfg)
    return result(cfg, measured, figures(ctx, cfg, measured))


EXPERIMENT = register(
    Experiment(
        id=ID,
        paper="p2",
        title="P2 Fig. 11: stability of the forward model",
        run=run,
        stages=functools.partial(P.stages, need=("model", "p2-test")),
    )
)
