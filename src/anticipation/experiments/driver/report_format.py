"""How the report formats a run: values, tables, durations, the header and derived quantities.

Everything here turns parts of a ``results.json`` document into plain text or rows; the HTML and
Markdown renderers (:mod:`~anticipation.experiments.driver.report_html`,
:mod:`~anticipation.experiments.driver.report_markdown`) only put them in markup. Tables show
the paper's column beside this run's (:func:`table_columns`); numbers get 4 significant digits
(:func:`format_value`); what P1 derives from two experiments is computed from both entries
(:func:`derived_rows`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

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

PAPER_TITLES = {
    "p1": "P1 — H. Hoffmann (2007), Perception through visuomotor anticipation in a mobile robot, "
    "Neural Networks 20, 22–33",
    "p2": "P2 — H. Hoffmann and R. Möller (2004), Action selection and mental transformation "
    "based on a chain of forward models",
    "p3": "P3 — E. Wieser and G. Cheng, Predictive action selector for generating meaningful "
    "robot behaviour from minimum amount of samples",
}
"""Section title of each paper."""

PAPER_SUFFIX = " (paper)"
"""A table column named ``"X (paper)"`` holds the paper's value of column ``"X"``."""

MAX_CELL = 160
UNCLIPPED = 1_000_000
"""Targets and tables are never cut; only the collapsed raw value dumps are (at ``MAX_CELL``)."""


def format_value(value: Any, max_len: int = MAX_CELL) -> str:
    """Format a JSON value for a table cell: 4 significant digits, short lists, ``—`` for none.

    Example:
        >>> format_value(0.123456), format_value([1, 2.5, None]), format_value(None)
        ('0.1235', '[1, 2.5, —]', '—')
    """
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "true" if value else "false"
    # too long to print, or beyond str()'s 4300-digit limit (bit length: 10 ** max_len is slow)
    if isinstance(value, int) and value.bit_length() > min(max_len - 1, 4000) * 3.3219:
        value = float(value) if abs(value) < 1e300 else (math.inf if value > 0 else -math.inf)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            text = str(value)
        elif value != 0 and (abs(value) >= 1e5 or abs(value) < 1e-3):
            text = f"{value:.3e}"
        else:
            text = f"{value:.4g}"
    elif isinstance(value, str):
        text = value or '""'
    elif isinstance(value, list):
        if len(value) > 12 and all(is_number(v) for v in value):
            nums = [float(v) for v in value]
            text = (
                f"{len(value)} values, {format_value(min(nums))} … {format_value(max(nums))}, "
                f"mean {format_value(sum(nums) / len(nums))}"
            )
        else:
            text = "[" + ", ".join(format_value(v, max_len) for v in value) + "]"
    elif isinstance(value, dict):
        text = "{" + ", ".join(f"{k}: {format_value(v, max_len)}" for k, v in value.items()) + "}"
    else:
        text = str(value)
    return text if len(text) <= max_len else text[: max_len - 1] + "…"


def is_number(value: Any) -> bool:
    """Whether a JSON value is a number (``bool`` is not)."""
    return isinstance(value, int | float) and not isinstance(value, bool)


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


def duration(seconds: float) -> str:
    """``12.3 s``, ``4 min 05 s`` or ``1 h 02 min``."""
    if seconds < 60:
        return f"{seconds:.1f} s"
    minutes, sec = divmod(seconds, 60)
    if minutes < 60:
        return f"{int(minutes)} min {sec:02.0f} s"
    hours, minutes = divmod(minutes, 60)
    return f"{int(hours)} h {int(minutes):02d} min"


def module_paper(module: str) -> str:
    """The paper package of an experiment module (``anticipation.experiments.p2.fig4``: ``p2``)."""
    return module.removeprefix("anticipation.experiments.").split(".")[0]


def papers_of(results: Mapping[str, Any]) -> list[str]:
    """The papers with an experiment or a failed import in ``results``, in report order."""
    papers = {e["paper_id"] for e in results["experiments"].values()}
    papers |= {module_paper(err["module"]) for err in results["import_errors"]}
    return [p for p in PAPER_TITLES if p in papers]


def entries_of(results: Mapping[str, Any], paper: str) -> list[tuple[str, Mapping[str, Any]]]:
    """``(id, entry)`` of every experiment of ``paper``, in run order."""
    return [(i, e) for i, e in results["experiments"].items() if e["paper_id"] == paper]


def run_lines(results: Mapping[str, Any]) -> list[tuple[str, str]]:
    """The report's header rows: scale, seed, version, machine, executor, counts."""
    machine = results["machine"]
    summary = results["summary"]
    return [
        ("scale", results["scale"]),
        ("seed", str(results["seed"])),
        ("anticipation version", results["version"]),
        ("started (UTC)", results["started_utc"]),
        ("total wall time", duration(results["seconds"]["total"])),
        (
            "machine",
            f"{machine['cpu']}, {machine['cpu_count']} usable cores; {machine['platform']}; "
            f"Python {machine['python']}"
            + (f", torch {machine['torch']}" if machine.get("torch") else ""),
        ),
        ("independent runs on", machine["executor"]),
        (
            "experiments",
            f"{summary['experiments']} run, {summary['ok']} ok, {summary['failed']} failed"
            + (
                f", {len(results['import_errors'])} modules failed to import"
                if results["import_errors"]
                else ""
            ),
        ),
        (
            "reproduction targets",
            f"{summary['met']} of {summary['targets']} met, {summary['missed']} missed"
            + (
                f" (software checks, not counted: {summary['software_checks_met']} of "
                f"{summary['software_checks']} passed)"
                if summary.get("software_checks")
                else ""
            ),
        ),
    ]


def derived_rows(results: Mapping[str, Any]) -> list[tuple[str, Any, Any]]:
    """(quantity, paper, this run) for what P1 derives from two experiments, where both ran.

    P1 §5: "the number of forward prediction steps [of the recursive search] was on average
    about 30 times higher than for obstacle avoidance" (8001 at depth 10 against 265, both
    totals over the 16 set-ups). Computed from ``p1.fig16``'s steps per training run at depth
    10 and ``p1.fig13``'s per-run totals (the mean over the runs both searched); absent when
    either did not run, failed, or lacks those values (e.g. depth 10 not swept at this scale).
    """
    exps = results.get("experiments") or {}
    search, avoid = exps.get("p1.fig16"), exps.get("p1.fig13")
    if not (search and avoid and search["status"] == avoid["status"] == "ok"):
        return []
    s_runs = (search.get("values") or {}).get("steps_total_depth10_per_run")
    a_runs = ((avoid.get("values") or {}).get("steps_total") or {}).get("per_run")
    if not (isinstance(s_runs, list) and isinstance(a_runs, list) and s_runs and a_runs):
        return []
    n = min(len(s_runs), len(a_runs))
    s_mean, a_mean = sum(s_runs[:n]) / n, sum(a_runs[:n]) / n
    ratio = s_mean / a_mean if a_mean > 0 else None
    return [
        (
            "P1 §5: prediction steps of the recursive search (depth 10) / of the obstacle "
            f"avoidance, 16 set-ups, mean over {n} training run(s)",
            "about 30 (8001 / 265)",
            ratio,
        )
    ]
