"""P3 Fig. 6: the visual feature predictor's output for several P (P3 §III-B.3).

Paper: over time steps 50–150 of the Fig. 4 interaction, the observed ``v_f`` (x position)
against the feature predictor's predictions made ``P`` steps earlier; "for small values of P
(e.g. 1, 2, or 3), the predicted sequence is close to the observed one. For large values of P
(e.g. 15), the predicted sequence shows deviations [...] especially for rapid changes".
Here: for every step t in 50–150 of trial 1 of Fig. 4 whose window of the 8 samples up to
``t - P`` was fully observed, the feature CTRNN recognises that window (fitting its initial
context state, with the self-motion compensation of :class:`FeatureSource`) and predicts
``P`` steps ahead; the prediction is compared with the observation at ``t``. As a yardstick the
values also give the error of holding the last observation.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from anticipation.experiments.base import Experiment, ExperimentResult, Figure, RunContext, register
from anticipation.experiments.p3 import _pipeline as P

ID = "p3.fig6"
HORIZONS = (1, 2, 3, 15)
"""P3 Fig. 6's prediction horizons P (steps)."""
STEPS = (50, 150)
"""P3 Fig. 6's time steps (first, last) of the Fig. 4 interaction."""


@dataclasses.dataclass(frozen=True)
class Fig6Config(P.P3Config):
    """P3's shared sizes plus Fig. 6's horizons and time steps.

    Attributes:
        horizons: prediction horizons P (steps), default P3's (1, 2, 3, 15).
        steps: first and last time step compared, default P3's (50, 150).
    """

    horizons: tuple[int, ...] = HORIZONS
    steps: tuple[int, int] = STEPS


def predictions(
    m: P.P3Models,
    run: dict,
    horizon: int,
    k: int = P.FEATURE_WINDOW,
    steps: tuple[int, int] = STEPS,
):
    """Predictions ``P = horizon`` steps ahead for every step of ``steps`` that has a window.

    Returns:
        ``(steps (n,), predicted (n, 2), observed (n, 2), held (n, 2))``.
    """
    v = run["v_obs"]
    seen = np.all(v >= 0, axis=1)
    offs = P.self_motion_offsets(m, run["c_opt"])
    lo, hi = steps
    hi = min(hi, len(v) - 1)
    out_steps, wins, base = [], [], []
    for t in range(lo, hi + 1):
        e = t - horizon
        s = e - k + 1
        if s < 0 or not seen[s : e + 1].all() or not seen[t]:
            continue
        w = v[s : e + 1] - (offs[s : e + 1] - offs[s])
        out_steps.append(t)
        wins.append(np.clip(w, 0.0, 1.0))
        base.append(offs[t] - offs[s])
    if not out_steps:
        return np.zeros(0, int), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2))
    out_steps = np.array(out_steps)
    pred = m.feature.predict_ahead(np.array(wins), horizon)[:, -1] + np.array(base)
    held = np.array([v[t - horizon] for t in out_steps])
    return out_steps, pred, v[out_steps], held


def measure(ctx: RunContext, cfg: Fig6Config) -> dict[str, Any]:
    """Per horizon: the predictions, their errors and the errors of holding the last value."""
    m = P.models(ctx, cfg)
    r0 = P.tracking_runs(ctx, cfg)[0]
    per: dict[int, dict[str, Any]] = {}
    for h in cfg.horizons:
        steps, pred, obs, held = predictions(m, r0, h, steps=cfg.steps)
        row: dict[str, Any] = {"steps": steps, "pred": pred, "n": int(len(steps))}
        if len(steps):
            e = np.linalg.norm(pred - obs, axis=1)
            e_hold = np.linalg.norm(held - obs, axis=1)
            row |= {
                "rmse": float(np.sqrt(np.mean(e**2))),
                "rmse_hold": float(np.sqrt(np.mean(e_hold**2))),
                "median": float(np.median(e)),
                "median_hold": float(np.median(e_hold)),
            }
        else:
            row |= dict.fromkeys(("rmse", "rmse_hold", "median", "median_hold"), float("nan"))
        per[h] = row
    return {"v_obs": r0["v_obs"], "per_horizon": per}


def figures(ctx: RunContext, cfg: Fig6Config, measured: dict[str, Any]) -> list[Figure]:
    """The observed x position and the predictions of every horizon."""
    plt = P.pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.6))
    lo, hi = cfg.steps
    v_obs = measured["v_obs"]
    t = np.arange(len(v_obs))
    sel = (t >= lo) & (t <= hi)
    vx = np.where(v_obs[:, 0] >= 0, v_obs[:, 0], np.nan)
    ax.plot(t[sel], vx[sel], "b-", lw=2, label="observed $v_f$ (x)")
    for h, row in measured["per_horizon"].items():
        if row["n"]:
            ax.plot(
                row["steps"], row["pred"][:, 0], ".-", ms=3, lw=0.7, label=f"predicted, P = {h}"
            )
    ax.set_xlabel("time step (1/7 s)")
    ax.set_ylabel("x (normalised image)")
    ax.set_title(f"P3 Fig. 6: feature prediction for several P ({cfg.scale})")
    ax.legend(fontsize=7)
    fig.tight_layout()
    rel = ctx.save_figure(fig, "p3_fig6.png", dpi=110)
    return [
        Figure(
            rel,
            "Paper: observed x position (blue) and predictions for several P over steps "
            "50-150 of Fig. 4: close for small P, deviating for P = 15 at rapid changes. "
            "This run: the same for trial 1 of Fig. 4 (points only where the 8-sample "
            "window was fully observed).",
        )
    ]


def result(cfg: Fig6Config, measured: dict[str, Any], figures: list[Figure]) -> ExperimentResult:
    """The result (no target: P3 describes the figure)."""
    per = measured["per_horizon"]

    def by_p(key: str) -> dict[str, Any]:
        return {str(h): per[h][key] for h in cfg.horizons}

    return ExperimentResult(
        id=ID,
        title="P3 Fig. 6: feature predictor output vs observation for several P",
        values={
            "rmse_by_P": by_p("rmse"),
            "rmse_hold_last_by_P": by_p("rmse_hold"),
            "median_error_by_P": by_p("median"),
            "median_error_hold_last_by_P": by_p("median_hold"),
            "n_points_by_P": by_p("n"),
            "steps": list(cfg.steps),
        },
        paper={"qualitative": "close for P = 1-3, deviations for P = 15 at rapid changes"},
        figures=figures,
        notes=P.scale_note(cfg)
        + " Errors are Euclidean, in normalised image units, over the plotted points. The RMSE "
        "is dominated by the cup's jumps, which no predictor of the past can foresee; between "
        "jumps the cup rests, so holding the last observation is a strong yardstick.",
    )


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring): measure, draw, report."""
    cfg = Fig6Config.for_scale(ctx.scale)
    measured = measure(ctx, cfg)
    return result(cfg, measured, figures(ctx, cfg, measured))


EXPERIMENT = register(
    Experiment(
        id=ID, paper="p3", title="P3 Fig. 6: feature prediction horizon", run=run, stages=P.stages
    )
)
