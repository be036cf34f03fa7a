"""How the report formats a run: values, tables, durations, the header and derived quantities.

Everything here turns parts of a ``results.json`` document into plain text or rows; the HTML and
Markdown renderers (:mod:`~anticipation.experiments.driver.report_html`,
:mod:`~anticipation.experiments.driver.report_markdown`) only put them in markup. Tables show
the paper's column beside this run's (:func:`table_columns`); numbers get 4 significant digits
(:func:`format_value`); what P1 derives from two experiments is computed from both entries
(:func:`derived_rows`).

This module holds the tables (:func:`table_columns`, :func:`column_header`, :func:`values_rows`);
one value's text is in :mod:`~anticipation.experiments.driver.report_cells` and what is said
about the run as a whole in :mod:`~anticipation.experiments.driver.report_run`. Their names are
importable from here.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from anticipation.experiments.driver.report_cells import (
    MAX_CELL,
    UNCLIPPED,
    duration,
    format_value,
    is_number,
)
from anticipation.experiments.driver.report_run import (
    PAPER_TITLES,
    derived_rows,
    entries_of,
    module_paper,
    papers_of,
    run_lines,
)

__all__ = [
    "MAX_CELL",
    "PAPER_SUFFIX",
    "PAPER_TITLES",
    "UNCLIPPED",
    "column_header",
    "derived_rows",
    "duration",
    "entries_of",
    "format_value",
    "is_number",
    "module_paper",
    "papers_of",
    "run_lines",
    "table_columns",
    "values_rows",
]

PAPER_SUFFIX = " (paper)"
"""A table column named ``"X (paper)"`` holds the paper's value of column ``"X"``."""


def _flatten(values: Mapping[str, Any], prefix: str = "", depth: int = 2) -> dict[str, Any]:
    """``{"a": {"b": 1}}`` → ``{"a.b": 1}`` down to ``depth`` levels (rest kept as is)."""
    flat: dict[str, Any] = {}
    for key, value in values.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and value and depth > 0:
            flat.update(_flatten(value, f"{name}.", depth - 1))
        else:
            flat[name] = value
    return flat


def table_columns(
    rows: Sequence[Mapping[str, Any]], paper_rows: Sequence[Mapping[str, Any]] | None = None
) -> tuple[list[str], list[dict[str, Any]]]:
    """Columns and rows of a results table with the paper's columns beside this run's.

    A table is a list of rows (dicts). A column ``"X (paper)"`` is the paper's value of ``"X"``
    and is placed just before it. Alternatively the experiment gives the paper's rows under
    the same table name in ``ExperimentResult.paper``; they are matched to this run's rows by
    the value of the first column (the row label) and merged as ``"X (paper)"`` columns.

    Args:
        rows: this run's rows.
        paper_rows: the paper's rows for the same table, if any.

    Returns:
        ``(columns, rows)`` with the merged rows.

    Example:
        >>> cols, _ = table_columns([{"method": "SA", "found": 0.9, "found (paper)": 1.0}])
        >>> cols
        ['method', 'found (paper)', 'found']
    """
    merged = [dict(r) for r in rows]
    label = next(iter(merged[0]), None) if merged else None
    if paper_rows and label is not None:
        by_label = {str(r.get(label)): r for r in paper_rows if isinstance(r, Mapping)}
        for row in merged:
            paper_row = by_label.get(str(row.get(label)), {})
            for key, value in paper_row.items():
                if key != label:
                    row.setdefault(f"{key}{PAPER_SUFFIX}", value)
    order: list[str] = []
    for row in merged:
        for key in row:
            if key not in order:
                order.append(key)
    columns: list[str] = []
    for key in order:
        if key.endswith(PAPER_SUFFIX) and key[: -len(PAPER_SUFFIX)] in order:
            continue  # placed with its partner
        partner = f"{key}{PAPER_SUFFIX}"
        if partner in order:
            columns.append(partner)
        columns.append(key)
    return columns, merged


def column_header(column: str, columns: Sequence[str]) -> str:
    """The header of ``column``: ``X · paper`` and ``X · this run`` where both columns exist."""
    if column.endswith(PAPER_SUFFIX) and column[: -len(PAPER_SUFFIX)] in columns:
        return f"{column[: -len(PAPER_SUFFIX)]} · paper"
    if f"{column}{PAPER_SUFFIX}" in columns:
        return f"{column} · this run"
    return column


def values_rows(entry: Mapping[str, Any]) -> list[tuple[str, Any, Any]]:
    """(quantity, paper, this run) for every measured value and every paper-only value."""
    tables = set(entry.get("tables") or {})
    values = _flatten({k: v for k, v in (entry.get("values") or {}).items() if k not in tables})
    paper = _flatten({k: v for k, v in (entry.get("paper") or {}).items() if k not in tables})
    rows = [(k, paper.get(k), v) for k, v in values.items()]
    rows += [(k, v, None) for k, v in paper.items() if k not in values]
    return rows
