"""The reproduction report: ``report.html`` (opens offline) and ``report.md`` (for a repository).

Both are rendered from the ``results.json`` document alone (:func:`write_report`), so a report
can be regenerated from a stored run with :func:`render_from_results`. Layout, for each paper
(P1, P2, P3) one section, for each experiment:

* its status: ``ok`` (computed or reused from the cache) or ``FAILED`` with the error and the
  traceback;
* every target the issues state, written out, with the paper's value, the measured value and
  a plain ``MET`` / ``MISSED``; software checks (targets of kind ``"software"``) are marked as
  such and never counted in the tally, which counts reproduction targets only;
* every figure the experiment wrote (beside the report in ``figures/``; GIFs of mental
  simulations animate in any browser), captioned with what the paper showed and what this run
  shows, and labelled with the run's scale;
* every table, with the paper's and this run's columns side by side (see :func:`table_columns`);
* the measured values next to the paper's values for the same keys; notes; the stages it
  built or reused, with their times.

The header gives the scale, seed, version, machine, executor, start time and timings, and a
summary of all experiments. Quantities that the papers derive from two experiments (P1 §5: the
recursive search's prediction steps against the obstacle avoidance's) are computed here from
both entries when both ran (:func:`derived_rows`). The HTML has no scripts and no external
resources.
"""

from __future__ import annotations

import html
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any
from urllib.parse import quote

from anticipation._atomic import write_text_atomic
from anticipation.experiments.driver.report_targets import (
    TargetRow,
    basis_label,
    mark_text,
    overview,
)

__all__ = [
    "PAPER_TITLES",
    "derived_rows",
    "format_value",
    "is_reproduction",
    "render_html",
    "render_markdown",
    "render_from_results",
    "table_columns",
    "targets_status",
    "write_report",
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

_MAX_CELL = 160
_UNCLIPPED = 1_000_000
"""Targets and tables are never cut; only the collapsed raw value dumps are (at ``_MAX_CELL``)."""


# ------------------------------------------------------------------------------ formatting


def format_value(value: Any, max_len: int = _MAX_CELL) -> str:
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
        if len(value) > 12 and all(_is_number(v) for v in value):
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


def _is_number(value: Any) -> bool:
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


def _header(column: str, columns: Sequence[str]) -> str:
    if column.endswith(PAPER_SUFFIX) and column[: -len(PAPER_SUFFIX)] in columns:
        return f"{column[: -len(PAPER_SUFFIX)]} · paper"
    if f"{column}{PAPER_SUFFIX}" in columns:
        return f"{column} · this run"
    return column


def _values_rows(entry: Mapping[str, Any]) -> list[tuple[str, Any, Any]]:
    """(quantity, paper, this run) for every measured value and every paper-only value."""
    tables = set(entry.get("tables") or {})
    values = _flatten({k: v for k, v in (entry.get("values") or {}).items() if k not in tables})
    paper = _flatten({k: v for k, v in (entry.get("paper") or {}).items() if k not in tables})
    rows = [(k, paper.get(k), v) for k, v in values.items()]
    rows += [(k, v, None) for k, v in paper.items() if k not in values]
    return rows


def _duration(seconds: float) -> str:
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


def _papers(results: Mapping[str, Any]) -> list[str]:
    papers = {e["paper_id"] for e in results["experiments"].values()}
    papers |= {module_paper(err["module"]) for err in results["import_errors"]}
    return [p for p in PAPER_TITLES if p in papers]


def _entries_of(results: Mapping[str, Any], paper: str) -> list[tuple[str, Mapping[str, Any]]]:
    return [(i, e) for i, e in results["experiments"].items() if e["paper_id"] == paper]


def _run_line(results: Mapping[str, Any]) -> list[tuple[str, str]]:
    machine = results["machine"]
    summary = results["summary"]
    return [
        ("scale", results["scale"]),
        ("seed", str(results["seed"])),
        ("anticipation version", results["version"]),
        ("started (UTC)", results["started_utc"]),
        ("total wall time", _duration(results["seconds"]["total"])),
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


def is_reproduction(target: Mapping[str, Any]) -> bool:
    """Whether a target (JSON form) is a reproduction target; a target without ``kind`` is one."""
    return target.get("kind", "reproduction") == "reproduction"


def targets_status(targets: Sequence[Mapping[str, Any]]) -> str:
    """``"targets met 2/3"`` over the reproduction targets, software checks named apart.

    Example:
        >>> targets_status([{"meets_target": True}, {"meets_target": False, "kind": "software"}])
        'targets met 1/1; software checks passed 0/1'
    """
    rep = [t for t in targets if is_reproduction(t)]
    soft = [t for t in targets if not is_reproduction(t)]
    text = f"targets met {sum(bool(t['meets_target']) for t in rep)}/{len(rep)}"
    if soft:
        text += f"; software checks passed {sum(bool(t['meets_target']) for t in soft)}/{len(soft)}"
    return text


def _targets_status(entry: Mapping[str, Any]) -> str:
    if entry["status"] == "failed":
        return "FAILED"
    targets = entry["targets"]
    if not targets:
        return "no targets"
    rep = [t for t in targets if is_reproduction(t)]
    soft = [t for t in targets if not is_reproduction(t)]
    text = f"{sum(bool(t['meets_target']) for t in rep)}/{len(rep)} met"
    if soft:
        text += f"; software checks {sum(bool(t['meets_target']) for t in soft)}/{len(soft)} passed"
    return text


def _target_text(target: Mapping[str, Any]) -> str:
    return target["target"] if is_reproduction(target) else f"[software check] {target['target']}"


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


# ------------------------------------------------------------------------------------ HTML

_CSS = """
body { font: 15px/1.45 system-ui, -apple-system, "Segoe UI", sans-serif; color: #1b1b1b;
       max-width: 1100px; margin: 0 auto; padding: 1.5em; }
h1 { font-size: 1.6em; } h2 { margin-top: 2.5em; border-bottom: 2px solid #ccc; }
h3 { margin-top: 2em; } code, pre { font: 13px/1.35 ui-monospace, monospace; }
table { border-collapse: collapse; margin: 0.6em 0 1.2em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; vertical-align: top; text-align: left; }
th { background: #f2f2f2; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
.met { color: #fff; background: #2e7d32; padding: 0 0.4em; border-radius: 3px; font-weight: 600; }
.missed { color: #fff; background: #c62828; padding: 0 0.4em; border-radius: 3px;
          font-weight: 600; }
.failed { border: 2px solid #c62828; background: #fdecea; padding: 0.6em 1em; }
.cached { color: #555; } .caveat { color: #6d4c00; font-size: 0.9em; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { color: #333; max-width: 900px; } .scale { color: #666; font-size: 0.9em; }
section.paper { break-before: page; }
nav a { margin-right: 1.2em; }
"""


def _esc(text: Any) -> str:
    return html.escape(str(text), quote=True)


def _cell(value: Any, max_len: int = _UNCLIPPED) -> str:
    cls = ' class="num"' if _is_number(value) else ""
    return f"<td{cls}>{_esc(format_value(value, max_len))}</td>"


def _html_table(header: Sequence[str] | None, rows: Sequence[Sequence[str]]) -> str:
    body = "".join("<tr>" + "".join(row) + "</tr>" for row in rows)
    if header is None:
        return f"<table><tbody>{body}</tbody></table>"
    head = "".join(f"<th>{_esc(h)}</th>" for h in header)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _badge(target: Mapping[str, Any]) -> str:
    badge = (
        '<span class="met">MET</span>'
        if target["meets_target"]
        else '<span class="missed">MISSED</span>'
    )
    caveat = target.get("caveat") or ""
    return badge + (f' <span class="caveat">{_esc(caveat)}</span>' if caveat else "")


def _html_overview(results: Mapping[str, Any]) -> str:
    """The targets at a glance: missed (with their values), then met, each qualified."""
    missed, met = overview(results)

    def rows(items: list[TargetRow]) -> list[list[str]]:
        return [
            [
                f'<td><a href="#{_esc(r.experiment)}"><code>{_esc(r.experiment)}</code></a></td>',
                f"<td>{_esc(r.target['target'])}</td>",
                f"<td>{_esc(basis_label(r.target))}</td>",
                _cell(r.target["paper"]),
                _cell(r.target["measured"]),
                f"<td>{_badge(r.target)}</td>",
            ]
            for r in items
        ]

    header = ["experiment", "target", "threshold", "paper", "measured", ""]
    out = ['<section id="targets"><h2>Reproduction targets</h2>']
    out.append(f"<h3>Missed ({len(missed)})</h3>")
    out.append(_html_table(header, rows(missed)) if missed else "<p>None.</p>")
    out.append(f"<h3>Met ({len(met)})</h3>")
    out.append(_html_table(header, rows(met)) if met else "<p>None.</p>")
    out.append("</section>")
    return "\n".join(out)


def _html_entry(exp_id: str, entry: Mapping[str, Any], scale: str) -> str:
    parts = [
        f'<article id="{_esc(exp_id)}"><h3>{_esc(entry["title"])} <code>{_esc(exp_id)}</code></h3>'
    ]
    if entry["status"] == "failed":
        parts.append(
            f'<div class="failed"><strong>FAILED</strong> after {_duration(entry["seconds"])}: '
            f"<code>{_esc(entry['error'])}</code><details><summary>traceback</summary>"
            f"<pre>{_esc(entry['traceback'])}</pre></details></div>"
        )
    else:
        how = (
            f'<span class="cached">reused from the cache (computed in '
            f"{_duration(entry['computed_seconds'])})</span>"
            if entry["cached"]
            else f"computed in {_duration(entry['seconds'])}"
        )
        parts.append(f"<p>Status: ok, {how}.</p>")
    if entry["targets"]:
        rows = [
            [
                f"<td>{_esc(_target_text(t))}</td>",
                f"<td>{_esc(basis_label(t))}</td>",
                _cell(t["paper"]),
                _cell(t["measured"]),
                f"<td>{_badge(t)}</td>",
            ]
            for t in entry["targets"]
        ]
        parts.append(
            "<h4>Targets</h4>" + _html_table(["target", "threshold", "paper", "measured", ""], rows)
        )
    for number, figure in enumerate(entry["figures"], 1):
        src = quote(Path(figure["path"]).as_posix())
        parts.append(
            f'<figure><img src="{_esc(src)}" alt="{_esc(exp_id)}, figure {number}">'
            f"<figcaption><strong>{_esc(exp_id)}, figure {number}.</strong> "
            f'{_esc(figure["caption"])} <span class="scale">[{_esc(scale)} scale]</span>'
            "</figcaption></figure>"
        )
    paper = entry.get("paper") or {}
    for name, rows in (entry.get("tables") or {}).items():
        paper_rows = paper.get(name) if isinstance(paper.get(name), list) else None
        columns, merged = table_columns(rows, paper_rows)
        body = [[_cell(row.get(c)) for c in columns] for row in merged]
        header = [_header(c, columns) for c in columns]
        parts.append(f"<h4>Table: {_esc(name)}</h4>" + _html_table(header, body))
    values = _values_rows(entry)
    if values:
        rows = [
            [f"<td><code>{_esc(k)}</code></td>", _cell(p, _MAX_CELL), _cell(v, _MAX_CELL)]
            for k, p, v in values
        ]
        parts.append(
            f"<details><summary>all measured values ({len(rows)})</summary>"
            + _html_table(["quantity", "paper", "this run"], rows)
            + "</details>"
        )
    if entry.get("notes"):
        parts.append(f"<h4>Notes</h4><p>{_esc(entry['notes'])}</p>")
    if entry["stages"]:
        rows = [
            [
                f"<td><code>{_esc(s['stage'])}</code></td>",
                f"<td>{'reused' if s['cached'] else 'built'}</td>",
                _cell(round(s["seconds"], 2)),
            ]
            for s in entry["stages"]
        ]
        parts.append(
            "<details><summary>stages</summary>"
            + _html_table(["stage", "", "seconds"], rows)
            + "</details>"
        )
    parts.append("</article>")
    return "\n".join(parts)


def render_html(results: Mapping[str, Any]) -> str:
    """The report as one HTML page.

    No scripts and no external resources; figures are relative links to ``figures/`` beside it.
    """
    scale = results["scale"]
    papers = _papers(results)
    out = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>anticipation: reproduction at the {_esc(scale)} scale</title>",
        f"<style>{_CSS}</style></head><body>",
        "<h1>Perception by mental simulation: reproduction report</h1>",
        "<p>Every experiment of the three papers, run in the simulated worlds from exploration "
        "to judgment; each measured number stands beside the paper's. Machine-readable: "
        '<a href="results.json">results.json</a>.</p>',
        _html_table(
            None,
            [[f"<th>{_esc(k)}</th>", f"<td>{_esc(v)}</td>"] for k, v in _run_line(results)],
        ),
    ]
    if papers:
        out.append(
            "<nav>"
            + "".join(f'<a href="#{p}">{_esc(PAPER_TITLES[p].split(" — ")[0])}</a>' for p in papers)
            + '<a href="#timings">timings</a></nav>'
        )
    out.append(_html_overview(results))
    rows = [
        [
            f'<td><a href="#{_esc(i)}"><code>{_esc(i)}</code></a></td>',
            f"<td>{_esc(e['title'])}</td>",
            f"<td>{_esc(_targets_status(e))}</td>",
            _cell(round(e["seconds"], 1)),
        ]
        for i, e in results["experiments"].items()
    ]
    if rows:
        out.append(
            "<h2>Summary</h2>" + _html_table(["id", "experiment", "targets", "seconds"], rows)
        )
    for paper in papers:
        out.append(f'<section class="paper" id="{paper}"><h2>{_esc(PAPER_TITLES[paper])}</h2>')
        for error in results["import_errors"]:
            if module_paper(error["module"]) == paper:
                out.append(
                    f'<div class="failed"><strong>FAILED to import</strong> '
                    f"<code>{_esc(error['module'])}</code>: <code>{_esc(error['error'])}</code>"
                    f"<details><summary>traceback</summary><pre>{_esc(error['traceback'])}"
                    "</pre></details></div>"
                )
        for exp_id, entry in _entries_of(results, paper):
            out.append(_html_entry(exp_id, entry, scale))
        derived = derived_rows(results) if paper == "p1" else []
        if derived:
            rows = [[f"<td>{_esc(k)}</td>", _cell(p), _cell(v)] for k, p, v in derived]
            out.append(
                "<article><h3>Across experiments</h3>"
                + _html_table(["quantity", "paper", "this run"], rows)
                + "</article>"
            )
        out.append("</section>")
    seconds = results["seconds"]
    rows = [["<td>discover experiments</td>", _cell(seconds["discover"])]]
    rows += [
        [f"<td>stage <code>{_esc(k)}</code></td>", _cell(v)] for k, v in seconds["stages"].items()
    ]
    rows += [
        [f"<td>experiment <code>{_esc(k)}</code></td>", _cell(v)]
        for k, v in seconds["experiments"].items()
    ]
    rows += [
        ["<td>report</td>", _cell(seconds["report"])],
        ["<th>total</th>", _cell(seconds["total"])],
    ]
    out.append(
        '<section id="timings"><h2>Timings</h2><p>Wall time in seconds. A stage\'s time excludes '
        "the stages built inside it; an experiment's time includes its stages.</p>"
        + _html_table(["", "seconds"], rows)
        + "</section>"
    )
    out.append("</body></html>")
    return "\n".join(out) + "\n"


# -------------------------------------------------------------------------------- Markdown


def _md(text: Any) -> str:
    return str(text).replace("\\", "\\\\").replace("|", "\\|").replace("\n", " ")


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(_md(h) for h in header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_md(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def _md_overview(results: Mapping[str, Any]) -> str:
    """The targets at a glance in Markdown: missed (with their values), then met."""
    missed, met = overview(results)

    def table(items: list[TargetRow]) -> str:
        if not items:
            return "None."
        rows = [
            [
                f"`{r.experiment}`",
                r.target["target"],
                basis_label(r.target),
                format_value(r.target["paper"], _UNCLIPPED),
                format_value(r.target["measured"], _UNCLIPPED),
                f"**{mark_text(r.target)}**",
            ]
            for r in items
        ]
        return _md_table(["experiment", "target", "threshold", "paper", "measured", ""], rows)

    return (
        f"## Reproduction targets\n\n### Missed ({len(missed)})\n\n{table(missed)}\n\n"
        f"### Met ({len(met)})\n\n{table(met)}"
    )


def _md_entry(exp_id: str, entry: Mapping[str, Any], scale: str) -> str:
    parts = [f"### {entry['title']} (`{exp_id}`)"]
    if entry["status"] == "failed":
        parts.append(
            f"**FAILED** after {_duration(entry['seconds'])}: `{entry['error']}`\n\n"
            "```\n" + entry["traceback"].rstrip() + "\n```"
        )
    elif entry["cached"]:
        parts.append(
            f"Status: ok, reused from the cache (computed in "
            f"{_duration(entry['computed_seconds'])})."
        )
    else:
        parts.append(f"Status: ok, computed in {_duration(entry['seconds'])}.")
    if entry["targets"]:
        rows = [
            [
                _target_text(t),
                basis_label(t),
                format_value(t["paper"], _UNCLIPPED),
                format_value(t["measured"], _UNCLIPPED),
                f"**{mark_text(t)}**",
            ]
            for t in entry["targets"]
        ]
        parts.append(
            "**Targets**\n\n" + _md_table(["target", "threshold", "paper", "measured", ""], rows)
        )
    for number, figure in enumerate(entry["figures"], 1):
        src = quote(Path(figure["path"]).as_posix())
        parts.append(
            f"![{exp_id}, figure {number}]({src})\n\n"
            f"*{exp_id}, figure {number}.* {_md(figure['caption'])} [{scale} scale]"
        )
    paper = entry.get("paper") or {}
    for name, rows in (entry.get("tables") or {}).items():
        paper_rows = paper.get(name) if isinstance(paper.get(name), list) else None
        columns, merged = table_columns(rows, paper_rows)
        body = [[format_value(row.get(c), _UNCLIPPED) for c in columns] for row in merged]
        parts.append(
            f"**Table: {name}**\n\n" + _md_table([_header(c, columns) for c in columns], body)
        )
    values = _values_rows(entry)
    if values:
        rows = [[f"`{k}`", format_value(p), format_value(v)] for k, p, v in values]
        parts.append(
            f"<details><summary>all measured values ({len(rows)})</summary>\n\n"
            + _md_table(["quantity", "paper", "this run"], rows)
            + "\n\n</details>"
        )
    if entry.get("notes"):
        parts.append(f"**Notes.** {entry['notes']}")
    return "\n\n".join(parts)


def render_markdown(results: Mapping[str, Any]) -> str:
    """The report as Markdown (GitHub tables; figures as relative links to ``figures/``)."""
    scale = results["scale"]
    out = [
        "# Perception by mental simulation: reproduction report",
        "Every experiment of the three papers, run in the simulated worlds from exploration to "
        "judgment; each measured number stands beside the paper's. Machine-readable: "
        "[results.json](results.json).",
        _md_table(["", ""], [[k, v] for k, v in _run_line(results)]),
        _md_overview(results),
    ]
    if results["experiments"]:
        rows = [
            [f"`{i}`", e["title"], _targets_status(e), f"{e['seconds']:.1f}"]
            for i, e in results["experiments"].items()
        ]
        out.append("## Summary\n\n" + _md_table(["id", "experiment", "targets", "seconds"], rows))
    for paper in _papers(results):
        out.append(f"## {PAPER_TITLES[paper]}")
        for error in results["import_errors"]:
            if module_paper(error["module"]) == paper:
                out.append(
                    f"**FAILED to import** `{error['module']}`: `{error['error']}`\n\n```\n"
                    + error["traceback"].rstrip()
                    + "\n```"
                )
        for exp_id, entry in _entries_of(results, paper):
            out.append(_md_entry(exp_id, entry, scale))
        derived = derived_rows(results) if paper == "p1" else []
        if derived:
            rows = [[k, format_value(p), format_value(v)] for k, p, v in derived]
            out.append(
                "### Across experiments\n\n" + _md_table(["quantity", "paper", "this run"], rows)
            )
    seconds = results["seconds"]
    rows = [["discover experiments", format_value(seconds["discover"])]]
    rows += [[f"stage `{k}`", format_value(v)] for k, v in seconds["stages"].items()]
    rows += [[f"experiment `{k}`", format_value(v)] for k, v in seconds["experiments"].items()]
    rows += [
        ["report", format_value(seconds["report"])],
        ["**total**", format_value(seconds["total"])],
    ]
    out.append(
        "## Timings\n\nWall time in seconds. A stage's time excludes the stages built inside it; "
        "an experiment's time includes its stages.\n\n" + _md_table(["", "seconds"], rows)
    )
    return "\n\n".join(out) + "\n"


# ---------------------------------------------------------------------------------- writing


def write_report(results: Mapping[str, Any], out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``out_dir/report.html`` and ``out_dir/report.md`` (atomically) from ``results``.

    Args:
        results: a ``results.json`` document (figure paths relative to ``out_dir``).
        out_dir: the run's output directory.

    Returns:
        ``(html_path, md_path)``.
    """
    out_dir = Path(out_dir)
    html_path = write_text_atomic(out_dir / "report.html", render_html(results))
    md_path = write_text_atomic(out_dir / "report.md", render_markdown(results))
    return html_path, md_path


def render_from_results(out_dir: str | Path) -> tuple[Path, Path]:
    """Re-render the reports of a finished run from its ``out_dir/results.json``."""
    from anticipation.experiments.driver.schema import check_results

    path = Path(out_dir) / "results.json"
    document = json.loads(path.read_text("utf-8"))
    check_results(document, source=str(path))
    return write_report(document, out_dir)
