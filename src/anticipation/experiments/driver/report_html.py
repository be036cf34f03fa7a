"""The report as one HTML page that opens offline: no scripts and no external resources.

Figures are relative links to ``figures/`` beside the page (GIFs of mental simulations animate
in any browser). The content and its order are the report's (:mod:`~anticipation.experiments.
driver.report`); this module only writes them as HTML.
"""

from __future__ import annotations

import html
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any
from urllib.parse import quote

from anticipation.experiments.driver.report_format import (
    MAX_CELL,
    PAPER_TITLES,
    UNCLIPPED,
    column_header,
    derived_rows,
    duration,
    entries_of,
    format_value,
    is_number,
    module_paper,
    papers_of,
    run_lines,
    table_columns,
    values_rows,
)
from anticipation.experiments.driver.report_targets import (
    TargetRow,
    basis_label,
    entry_status,
    overview,
    target_text,
)

__all__ = ["render_html"]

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


def _cell(value: Any, max_len: int = UNCLIPPED) -> str:
    cls = ' class="num"' if is_number(value) else ""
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
            f'<div class="failed"><strong>FAILED</strong> after {duration(entry["seconds"])}: '
            f"<code>{_esc(entry['error'])}</code><details><summary>traceback</summary>"
            f"<pre>{_esc(entry['traceback'])}</pre></details></div>"
        )
    else:
        how = (
            f'<span class="cached">reused from the cache (computed in '
            f"{duration(entry['computed_seconds'])})</span>"
            if entry["cached"]
            else f"computed in {duration(entry['seconds'])}"
        )
        parts.append(f"<p>Status: ok, {how}.</p>")
    if entry["targets"]:
        rows = [
            [
                f"<td>{_esc(target_text(t))}</td>",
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
        header = [column_header(c, columns) for c in columns]
        parts.append(f"<h4>Table: {_esc(name)}</h4>" + _html_table(header, body))
    values = values_rows(entry)
    if values:
        rows = [
            [f"<td><code>{_esc(k)}</code></td>", _cell(p, MAX_CELL), _cell(v, MAX_CELL)]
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
    papers = papers_of(results)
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
            [[f"<th>{_esc(k)}</th>", f"<td>{_esc(v)}</td>"] for k, v in run_lines(results)],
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
            f"<td>{_esc(entry_status(e))}</td>",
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
        for exp_id, entry in entries_of(results, paper):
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
