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

import numpy as np

from anticipation.experiments.base import Experiment, ExperimentResult, Figure, RunContext, register
from anticipation.experiments.p3 import _pipeline as P

ID = "p3.fig6"
HORIZONS = (1, 2, 3, 15)
STEPS = (50, 150)


def predictions(m: P.P3Models, run: dict, horizon: int, k: int = P.FEATURE_WINDOW):
    """Predictions ``P = horizon`` steps ahead for every step of ``STEPS`` that has a window.

    Returns:
        ``(steps (n,), predicted (n, 2), observed (n, 2), held (n, 2))``.
    """
    v = run["v_obs"]
    seen = np.all(v >= 0, axis=1)
    offs = P.self_motion_offsets(m, run["c_opt"])
    lo, hi = STEPS
    hi = min(hi, len(v) - 1)
    steps, wins, base = [], [], []
    for t in range(lo, hi + 1):
        e = t - horizon
        s = e - k + 1
        if s < 0 or not seen[s : e + 1].all() or not seen[t]:
            continue
        w = v[s : e + 1] - (offs[s : e + 1] - offs[s])
        steps.append(t)
        wins.append(np.clip(w, 0.0, 1.0))
        base.append(offs[t] - offs[s])
    if not steps:
        return np.zeros(0, int), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2))
    steps = np.array(steps)
    pred = m.feature.predict_ahead(np.array(wins), horizon)[:, -1] + np.array(base)
    held = np.array([v[t - horizon] for t in steps])
    return steps, pred, v[steps], held


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring)."""
    m = P.models(ctx)
    r0 = P.tracking_runs(ctx)[0]
    plt = P.pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.6))
    lo, hi = STEPS
    t = np.arange(len(r0["v_obs"]))
    sel = (t >= lo) & (t <= hi)
    vx = np.where(r0["v_obs"][:, 0] >= 0, r0["v_obs"][:, 0], np.nan)
    ax.plot(t[sel], vx[sel], "b-", lw=2, label="observed $v_f$ (x)")
    rmse, rmse_hold, n, med, med_hold = {}, {}, {}, {}, {}
    for h in HORIZONS:
        steps, pred, obs, held = predictions(m, r0, h)
        n[h] = int(len(steps))
        if len(steps):
            e = np.linalg.norm(pred - obs, axis=1)
            e_hold = np.linalg.norm(held - obs, axis=1)
            rmse[h] = float(np.sqrt(np.mean(e**2)))
            rmse_hold[h] = float(np.sqrt(np.mean(e_hold**2)))
            med[h] = float(np.median(e))
            med_hold[h] = float(np.median(e_hold))
            ax.plot(steps, pred[:, 0], ".-", ms=3, lw=0.7, label=f"predicted, P = {h}")
        else:
            rmse[h] = rmse_hold[h] = med[h] = med_hold[h] = float("nan")
    ax.set_xlabel("time step (1/7 s)")
    ax.set_ylabel("x (normalised image)")
    ax.set_title(f"P3 Fig. 6: feature prediction for several P ({ctx.scale})")
    ax.legend(fontsize=7)
    fig.tight_layout()
    rel = ctx.save_figure(fig, "p3_fig6.png", dpi=110)
    return ExperimentResult(
        id=ID,
        title="P3 Fig. 6: feature predictor output vs observation for several P",
        values={
            "rmse_by_P": {str(h): rmse[h] for h in HORIZONS},
            "rmse_hold_last_by_P": {str(h): rmse_hold[h] for h in HORIZONS},
            "median_error_by_P": {str(h): med[h] for h in HORIZONS},
            "median_error_hold_last_by_P": {str(h): med_hold[h] for h in HORIZONS},
            "n_points_by_P": {str(h): n[h] for h in HORIZONS},
            "steps": list(STEPS),
        },
        paper={"qualitative": "close for P = 1-3, deviations for P = 15 at rapid changes"},
        figures=[
            Figure(
                rel,
                "Paper: observed x position (blue) and predictions for several P over steps "
                "50-150 of Fig. 4: close for small P, deviating for P = 15 at rapid changes. "
                "This run: the same for trial 1 of Fig. 4 (points only where the 8-sample "
                "window was fully observed).",
            )
        ],
        notes=P.scale_note(ctx)
        + " Errors are Euclidean, in normalised image units, over the plotted points. The RMSE "
        "is dominated by the cup's jumps, which no predictor of the past can foresee; between "
        "jumps the cup rests, so holding the last observation is a strong yardstick.",
    )


EXPERIMENT = register(
    Experiment(id=ID, paper="p3", title="P3 Fig. 6: feature prediction horizon", run=run)
)
