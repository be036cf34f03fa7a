"""The targets of P2 Table 1 (``p2.table1``): SA and Powell against P2's rows, CEM against both."""

from __future__ import annotations

from anticipation.experiments.base import Target
from anticipation.experiments.p2._goal_runs import METHODS
from anticipation.experiments.p2._table1_outputs import LABELS, better_of_sa_powell
from anticipation.experiments.p2._table1_rows import PAPER, ROWS, _at_least_as_good


def targets_of(rows: dict[str, dict], pooled: dict[str, dict], n_seeds: int) -> list[Target]:
    """Table 1's targets from the first seed's ``rows`` and the ``pooled`` rows, per method."""
    targets = []
    for m in ("anneal", "powell"):
        ok = _at_least_as_good(rows[m], PAPER[m])
        targets.append(
            Target(
                f"Table 1, {LABELS[m]}: every row at least as good as the paper's",
                {k: rows[m][k] for k, _, _ in ROWS} | {"rows_met": ok},
                all(ok.values()),
                paper={k: PAPER[m][k] for k, _, _ in ROWS},
                basis="paper",
            )
        )
    better = better_of_sa_powell(pooled)
    ok_cem = _at_least_as_good(pooled["cem"], better)
    n_pooled = pooled["cem"]["n_runs"]
    targets.append(
        Target(
            "Table 1, CEM: every row at least as good as the better of SA and Powell, all three "
            f"on the same {n_pooled} goals per method ({n_seeds} goal "
            f"seed{'s' if n_seeds > 1 else ''}, pooled)",
            {k: pooled["cem"][k] for k, _, _ in ROWS}
            | {"better_of_sa_powell": {k: better[k] for k, _, _ in ROWS}, "rows_met": ok_cem},
            all(ok_cem.values()),
            paper=None,
        )
    )
    collisions = sum(pooled[m]["collisions"] for m in METHODS)
    targets.append(
        Target("no collisions (all methods)", collisions, collisions == 0, paper=0, basis="paper")
    )
    return targets
