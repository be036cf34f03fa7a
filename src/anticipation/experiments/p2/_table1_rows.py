"""P2 Table 1's rows from the run records of :func:`._goal_runs.goal_sequence`.

Row definitions (P2 §3.2 and ours) are in the docstring of ``p2.table1``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

EXACT_PX = 0.5
"""A final value within this distance of the goal counts as an exact hit."""

ROWS: tuple[tuple[str, str, bool], ...] = (
    ("found", "Found solution (%)", True),
    ("exact", "Exact hits (%)", True),
    ("within_one", "Close within one pixel (%)", True),
    ("closer", "Closer to goal (%)", True),
    ("right_direction", "Right direction (%)", True),
    ("mse_per_link", "Mean squared error/link (px²)", False),
    ("mean_links", "Mean number of links", False),
)
"""(key, label, higher is better)."""
FINAL_ERROR_ROW = ("mse", "Mean squared error, not per link (px², not a paper row)", False)
"""Reported beside :data:`ROWS` in the pooled comparison; not one of P2's rows."""

PAPER: dict[str, dict[str, float]] = {
    "anneal": {
        "found": 99.0,
        "exact": 18.0,
        "within_one": 41.0,
        "closer": 85.0,
        "right_direction": 91.0,
        "mse_per_link": 4.4,
        "mean_links": 2.8,
        "collisions": 0,
    },
    "powell": {
        "found": 96.0,
        "exact": 15.0,
        "within_one": 46.0,
        "closer": 83.0,
        "right_direction": 91.0,
        "mse_per_link": 2.6,
        "mean_links": 2.5,
        "collisions": 0,
    },
}
"""P2 Table 1 (100 runs per method)."""


def _run_arrays(records: list[dict[str, Any]]) -> tuple[np.ndarray, ...]:
    """``(target, initial, final, links, found)`` of run records, one entry per run."""
    return (
        np.array([r["target"] for r in records]),
        np.array([r["initial"] for r in records]),
        np.array([r["final"] for r in records]),
        np.array([r["n_links"] for r in records], dtype=float),
        np.array([r["found"] for r in records]),
    )


def _closer_and_right(t: np.ndarray, i: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, ...]:
    """Per run, P2 §3.2's rows *closer to goal* and *right direction*.

    Closer: the final value is nearer the goal than it is to the initial value.
    Right direction: the value changed in the direction of the goal.
    """
    return np.abs(f - t) < np.abs(f - i), np.sign(f - i) == np.sign(t - i)


def summarise(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Table 1's rows (percentages, px², links) and the collision count from run records."""
    t, i, f, links, found = _run_arrays(records)
    err = np.abs(f - t)
    closer, right = _closer_and_right(t, i, f)
    pct = lambda mask: 100.0 * float(np.mean(mask))  # noqa: E731
    return {
        "found": pct(found),
        "exact": pct(err < EXACT_PX),
        "within_one": pct(err <= 1.0),
        "closer": pct(closer),
        "right_direction": pct(right),
        # not a paper row: ended closer to the goal than it started (module docstring)
        "closer_than_start": pct(np.abs(f - t) < np.abs(i - t)),
        "mse_per_link": float(np.mean((f - t) ** 2 / links)),
        # not a paper row: the final squared error itself, which dividing by the number of
        # links hides (a longer chain lowers the per-link row at the same final error)
        "mse": float(np.mean((f - t) ** 2)),
        "mean_links": float(links[found].mean()) if found.any() else float("nan"),
        "collisions": int(sum(r["contact"] for r in records)),
        # a robot left touching a brick often stays pinned there, so its next runs collide too;
        # an episode is a colliding run whose predecessor in the sequence did not collide
        "contact_episodes": int(
            sum(
                r["contact"] and not (k > 0 and prev["contact"] and prev["run"] == r["run"] - 1)
                for k, (prev, r) in enumerate(zip([None, *records[:-1]], records, strict=True))
            )
        ),
        "prediction_mse_per_sector_per_link": float(
            np.mean([r["prediction_mse_per_sector"] / r["n_links"] for r in records])
        ),
        "n_runs": len(records),
    }


def standard_errors(records: list[dict[str, Any]]) -> dict[str, float]:
    """Standard error of each row of :func:`summarise` (binomial for the percentages)."""
    t, _, f, links, found = _run_arrays(records)
    rows = summarise(records)
    n = len(records)
    out = {
        key: 100.0 * float(np.sqrt(rows[key] / 100.0 * (1.0 - rows[key] / 100.0) / n))
        for key in ("found", "exact", "within_one", "closer", "right_direction")
    }
    per_link = (f - t) ** 2 / links
    out["mse_per_link"] = float(per_link.std(ddof=1) / np.sqrt(n)) if n > 1 else float("nan")
    sq = (f - t) ** 2
    out["mse"] = float(sq.std(ddof=1) / np.sqrt(n)) if n > 1 else float("nan")
    k = int(found.sum())
    out["mean_links"] = float(links[found].std(ddof=1) / np.sqrt(k)) if k > 1 else float("nan")
    return out


NEAR_GOAL_PX = 1.0
"""A run *starts near the goal* when its initial value is within this of the goal value."""


def near_goal_failures(records: list[dict[str, Any]]) -> dict[str, int]:
    """How many of the "closer" and "right direction" failures started near the goal.

    A run whose initial value is already within ``NEAR_GOAL_PX`` of the goal needs a change
    smaller than the world's execution error, so whether it ends closer, or moves the value the
    right way, is mostly chance. The number of such runs differs between optimisers, since the
    robot is not moved back between runs and each optimiser's path sets the next start.
    """
    t, i, f, _, _ = _run_arrays(records)
    near = np.abs(i - t) < NEAR_GOAL_PX
    closer, right = _closer_and_right(t, i, f)
    not_closer, wrong = ~closer, ~right
    return {
        "runs": len(records),
        "runs_starting_near_goal": int(near.sum()),
        "not_closer": int(not_closer.sum()),
        "not_closer_starting_near_goal": int((not_closer & near).sum()),
        "wrong_direction": int(wrong.sum()),
        "wrong_direction_starting_near_goal": int((wrong & near).sum()),
    }


def _at_least_as_good(measured: dict[str, float], reference: dict[str, float]) -> dict[str, bool]:
    out = {}
    for key, _, higher in ROWS:
        m, ref = measured[key], reference[key]
        out[key] = bool(np.isfinite(m) and (m >= ref if higher else m <= ref))
    return out
