"""P2 Table 1's tables and figure, from the rows :mod:`._table1_rows` computes."""

from __future__ import annotations

from typing import Any

import numpy as np

from anticipation.experiments.base import Figure, RunContext
from anticipation.experiments.p2 import _pipeline as P
from anticipation.experiments.p2._goal_runs import METHODS
from anticipation.experiments.p2._table1_rows import FINAL_ERROR_ROW, PAPER, ROWS

LABELS = {"anneal": "Sim. Anneal.", "powell": "Powell", "cem": "CEM"}
"""The methods' names in the tables and figures."""


def better_of_sa_powell(pooled: dict[str, dict]) -> dict[str, float]:
    """Per row (and the final error), the better of SA's and Powell's pooled values."""
    return {
        key: (max if higher else min)(pooled["anneal"][key], pooled["powell"][key])
        for key, _, higher in (*ROWS, FINAL_ERROR_ROW)
    }


def tables(rows: dict, pooled: dict, pooled_se: dict) -> dict[str, list[dict[str, Any]]]:
    """``table1`` (first seed, beside the paper) and ``table1_pooled`` (mean ± standard error)."""
    table = [
        {
            "row": label,
            "paper SA": PAPER["anneal"][key],
            "paper Powell": PAPER["powell"][key],
            "SA": rows["anneal"][key],
            "Powell": rows["powell"][key],
            "CEM": rows["cem"][key],
        }
        for key, label, _ in ROWS
    ]
    table.append(
        {
            "row": "Collisions",
            "paper SA": 0,
            "paper Powell": 0,
            "SA": rows["anneal"]["collisions"],
            "Powell": rows["powell"]["collisions"],
            "CEM": rows["cem"]["collisions"],
        }
    )
    better = better_of_sa_powell(pooled)
    pooled_table = [
        {
            "row": label,
            **{LABELS[m]: f"{pooled[m][key]:.3g} ± {pooled_se[m][key]:.2g}" for m in METHODS},
            "CEM − better": f"{pooled['cem'][key] - better[key]:+.3g}",
        }
        for key, label, _ in (*ROWS, FINAL_ERROR_ROW)
    ]
    return {"table1": table, "table1_pooled": pooled_table}


def table1_figure(ctx: RunContext, scale: str, scene: Any, by_method: dict, rows: dict) -> Figure:
    """Left, the executed paths of the first runs of each method; right, the rows."""
    plt = P.pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8))
    ax = axes[0]
    P.draw_circle(ax, scene)
    colors = {"anneal": "tab:blue", "powell": "tab:orange", "cem": "tab:green"}
    for m in METHODS:
        for rec in by_method[m][:10]:
            xy = np.array(rec["path"])[:, :2]
            ax.plot(xy[:, 0], xy[:, 1], "-", color=colors[m], lw=1, alpha=0.7)
            ax.plot(xy[-1, 0], xy[-1, 1], ".", color=colors[m])
        ax.plot([], [], "-", color=colors[m], label=LABELS[m])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("executed paths (first runs of each method)")
    ax.legend(fontsize=7)
    ax = axes[1]
    keys = [k for k, _, higher in ROWS if higher]
    x = np.arange(len(keys))
    w = 0.16
    bars = [
        ("paper SA", PAPER["anneal"], colors["anneal"], 0.35),
        ("paper Powell", PAPER["powell"], colors["powell"], 0.35),
        ("SA", rows["anneal"], colors["anneal"], 1.0),
        ("Powell", rows["powell"], colors["powell"], 1.0),
        ("CEM", rows["cem"], colors["cem"], 1.0),
    ]
    for j, (name, vals, color, alpha) in enumerate(bars):
        ax.bar(x + (j - 2) * w, [vals[k] for k in keys], w, label=name, color=color, alpha=alpha)
    ax.set_xticks(x, [k.replace("_", " ") for k in keys], rotation=20, fontsize=8)
    ax.set_ylabel("% of runs")
    ax.set_title(f"Table 1 rows ({scale} scale)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    rel = ctx.save_figure(fig, "p2_table1.png", dpi=120)
    return Figure(
        rel,
        "P2 Table 1 / Fig. 12: the paper's SA and Powell rows beside this run's SA, Powell and "
        "CEM; left, the robot's executed paths in the circle (cf. Fig. 12).",
    )
