"""P2 Fig. 4: the distribution of the exploration's wheel velocities (P2 §2.2).

P2 §2.2: each series drew v_L and v_R from −60 … 60 mm/s in steps of 20 mm/s, both zero
discarded (48 pairs); near an obstacle only forward or backward movements were allowed, and
rotations were otherwise chosen more often "to adjust toward a balanced distribution". "Totally,
5466 intervals with 6808 images were recorded. The velocities were roughly evenly distributed
(Fig. 4). There was a slight dominance for straight movements (v_L = v_R) and a lack for
combinations like v_L = 0 and v_R = 20 mm/sec", which P2 explains by the chain between the front
and back wheels making the robot stick to the floor in slow turns. Fig. 4 shows the counts per
pair as grey levels from 0 (black) to 200 (white).

Protocol. The commanded pairs of the kept ``p2-train`` intervals of this run (the dataset the
sector model is trained on, ``_p2_pipeline.load``) are counted on the 7 × 7 grid. Reported: the
counts, intervals and images (P2: 5 466 and 6 808), the counts' mean, minimum, maximum and
coefficient of variation over the 48 pairs, the mean count of the six straight pairs over that of
the other pairs, and the counts of the slow turns P2 names ((0, ±20), (±20, 0)) over the mean.
The simulated robot does not stick to the floor, so the last two are reported, not targeted.

Targets: every one of the 48 pairs occurs and (0, 0) never; "roughly evenly distributed", read as
every pair's count within a factor of two of the mean count.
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

ID = "p2.fig4"
SPEEDS = np.arange(-60.0, 61.0, 20.0)
"""The wheel speeds of P2's grid, mm/s."""
EVEN_FACTOR = 2.0
"""'Roughly even': every pair within this factor of the mean count."""
PAPER = {
    "intervals": 5466,
    "images": 6808,
    "pairs": 48,
    "grey_scale_max": 200,
    "shape": "roughly even; slight dominance of v_L = v_R; a lack at (0, 20)",
}


def velocity_counts(commands: np.ndarray) -> np.ndarray:
    """Counts [7, 7] of commanded pairs on P2's grid: rows v_L, columns v_R (−60 … 60 mm/s).

    Raises:
        ValueError: a command off the 20 mm/s grid.
    """
    c = np.asarray(commands, dtype=np.float64).reshape(-1, 2)
    idx = np.rint((c + 60.0) / 20.0).astype(int)
    off = (np.abs(idx * 20.0 - 60.0 - c) > 1e-6).any(axis=1) | (idx < 0).any(1) | (idx > 6).any(1)
    if off.any():
        raise ValueError(
            f"p2.fig4: {int(off.sum())} commands off the 20 mm/s grid, e.g. {c[off][0]}"
        )
    counts = np.zeros((7, 7), dtype=np.int64)
    np.add.at(counts, (idx[:, 0], idx[:, 1]), 1)
    return counts


def shape_of(counts: np.ndarray) -> dict[str, float]:
    """Summary of a 7 × 7 count grid over its 48 non-zero pairs (see the module docstring)."""
    mask = np.ones((7, 7), dtype=bool)
    mask[3, 3] = False
    pairs = counts[mask].astype(np.float64)
    mean = float(pairs.mean())
    diag = np.eye(7, dtype=bool) & mask
    slow = [(3, 4), (3, 2), (4, 3), (2, 3)]  # (0, ±20) and (±20, 0)
    return {
        "mean": mean,
        "min": float(pairs.min()),
        "max": float(pairs.max()),
        "cv": float(pairs.std() / mean) if mean else float("nan"),
        "pairs_present": int((pairs > 0).sum()),
        "zero_pair_count": int(counts[3, 3]),
        "straight_over_others": float(counts[diag].mean() / counts[mask & ~diag].mean())
        if counts[mask & ~diag].mean()
        else float("nan"),
        "slow_turns_over_mean": float(np.mean([counts[k] for k in slow]) / mean) if mean else 0.0,
    }


@dataclasses.dataclass(frozen=True)
class Fig4Config(P.P2Config):
    """Fig. 4's config: P2's shared sizes (Fig. 4 counts the p2-train dataset's commands)."""


def measure(ctx: RunContext, cfg: Fig4Config) -> dict[str, Any]:
    """The 7 × 7 counts of the p2-train commands, their shape, intervals and images."""
    ds = P.load(ctx, "p2-train")
    counts = velocity_counts(ds.commands)
    return {
        "counts": counts,
        "shape": shape_of(counts),
        "intervals": int(ds.n_patterns),
        "images": int(ds.n_frames),
    }


def figures(ctx: RunContext, cfg: Fig4Config, measured: dict[str, Any]) -> list[Figure]:
    """The counts as grey levels (P2's scale, white = 200, at paper scale)."""
    counts = measured["counts"]
    plt = P.pyplot()
    fig, ax = plt.subplots(figsize=(4.4, 3.8))
    vmax = max(PAPER["grey_scale_max"], int(counts.max())) if cfg.scale == "paper" else None
    im = ax.imshow(counts, cmap="gray", vmin=0, vmax=vmax, origin="lower")
    ax.set_xticks(range(7), [f"{v:g}" for v in SPEEDS])
    ax.set_yticks(range(7), [f"{v:g}" for v in SPEEDS])
    ax.set_xlabel("v_R (mm/s)")
    ax.set_ylabel("v_L (mm/s)")
    ax.set_title(f"P2 Fig. 4 ({cfg.scale} scale, {measured['intervals']} intervals)", fontsize=9)
    fig.colorbar(im, ax=ax, label="intervals")
    fig.tight_layout()
    rel = ctx.save_figure(fig, "p2_fig4_velocities.png", dpi=120)
    return [
        Figure(
            rel,
            "P2 Fig. 4: intervals per commanded pair (v_L, v_R) of the training exploration, "
            "black = 0 (P2: white = 200, 5 466 intervals, roughly even, a slight dominance "
            "of straight movements, a lack at (0, 20) from the robot sticking in slow "
            "turns, which the simulation does not model).",
        )
    ]


def result(cfg: Fig4Config, measured: dict[str, Any], figures: list[Figure]) -> ExperimentResult:
    """The two targets, the count table and the result."""
    counts, shape = measured["counts"], measured["shape"]
    n_int, n_img = measured["intervals"], measured["images"]
    even = (
        shape["min"] >= shape["mean"] / EVEN_FACTOR and shape["max"] <= shape["mean"] * EVEN_FACTOR
    )
    table = [
        {
            "v_L (mm/s)": f"{SPEEDS[i]:g}",
            **{f"v_R={SPEEDS[j]:g}": int(counts[i, j]) for j in range(7)},
        }
        for i in range(6, -1, -1)
    ]
    return ExperimentResult(
        id=ID,
        title="P2 Fig. 4: distribution of the exploration's wheel velocities",
        values={"counts": counts, "intervals": n_int, "images": n_img, **shape},
        paper=PAPER,
        targets=[
            Target(
                "all 48 velocity pairs occur, (0, 0) never",
                {"pairs_present": shape["pairs_present"], "zero_pair": shape["zero_pair_count"]},
                shape["pairs_present"] == 48 and shape["zero_pair_count"] == 0,
                paper="48 pairs, (0, 0) discarded",
                basis="paper",
            ),
            Target(
                f"roughly evenly distributed: every pair's count within a factor of "
                f"{EVEN_FACTOR:g} of the mean count",
                {k: shape[k] for k in ("min", "mean", "max", "cv")},
                bool(even),
                paper="roughly evenly distributed",
            ),
        ],
        figures=figures,
        tables={"intervals per velocity pair": table},
        notes=P.scale_note(cfg)
        + f" {n_int} intervals and {n_img} images (P2: 5 466 and 6 808). Straight pairs over "
        f"the others: {shape['straight_over_others']:.2f} (P2: a slight dominance); slow turns "
        f"(0, ±20), (±20, 0) over the mean: {shape['slow_turns_over_mean']:.2f} (P2: a lack, "
        "from the chain between the wheels, not simulated).",
    )


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring): measure, draw, judge."""
    cfg = Fig4Config.for_scale(ctx.scale)
    measured = measure(ctx, cfg)
    return result(cfg, measured, figures(ctx, cfg, measured))


EXPERIMENT = register(
    Experiment(
        id=ID,
        paper="p2",
        title="P2 Fig. 4: exploration velocity distribution",
        run=run,
        stages=functools.partial(P.stages, need=("p2-train",)),
    )
)
