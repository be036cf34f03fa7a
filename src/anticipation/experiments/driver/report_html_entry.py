"""One experiment's article in the HTML report: status, targets, figures, tables, values, stages.

The page around it is :mod:`~anticipation.experiments.driver.report_html`; the content and its
order are the report's (:mod:`~anticipation.experiments.driver.report`).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any
from urllib.parse import quote

from anticipation.experiments.driver.report_format import (
    MAX_CELL,
    column_header,
    duration,
    table_columns,
    values_rows,
)
from anticipation.experiments.driver.report_html_markup import badge, cell, esc, html_table
from anticipation.experiments.driver.report_targets import basis_label, target_text

__all__ = ["html_entry"]


def html_entry(exp_id: str, entry: Mapping[str, Any], scale: str) -> str:
    """The ``<article>`` of experiment ``exp_id`` (its ``results.json`` entry) at ``scale``."""
    parts = [
        f'<article id="{esc(exp_id)}"><h3>{esc(entry["title"])} <code>{esc(exp_id)}</code></h3>'
    ]
    if entry["status"] == "failed":
        parts.append(
            f'<div class="failed"><strong>FAILED</strong> after {duration(entry["seconds"])}: '
            f"<code>{esc(entry['error'])}</code><details><summary>traceback</summary>"
            f"<pre>{esc(entry['traceback'])}</pre></details></div>"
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
                f"<td>{esc(target_text(t))}</td>",
                f"<td>{esc(basis_label(t))}</td>",
                cell(t["paper"]),
                cell(t["measured"]),
                f"<td>{badge(t)}</td>",
            ]
            for t in entry["targets"]
        ]
        parts.append(
            "<h4>Targets</h4>" + html_table(["target", "threshold", "paper", "measured", ""], rows)
        )
    for number, figure in enumerate(entry["figures"], 1):
        src = quote(Path(figure["path"]).as_posix())
        parts.append(
            f'<figure><img src="{esc(src)}" alt="{esc(exp_id)}, figure {number}">'
            f"<figcaption><strong>{esc(exp_id)}, figure {number}.</strong> "
            f'{esc(figure["caption"])} <span class="scale">[{esc(scale)} scale]</span>'
            "</figcaption></figure>"
        )
    paper = entry.get("paper") or {}
    for name, rows in (entry.get("tables") or {}).items():
        paper_rows = paper.get(name) if isinstance(paper.get(name), list) else None
        columns, merged = table_columns(rows, paper_rows)
        body = [[cell(row.get(c)) for c in columns] for row in merged]
        header = [column_header(c, columns) for c in columns]
        parts.append(f"<h4>Table: {esc(name)}</h4>" + html_table(header, body))
    values = values_rows(entry)
    if values:
        rows = [
            [f"<td><code>{esc(k)}</code></td>", cell(p, MAX_CELL), cell(v, MAX_CELL)]
            for k, p, v in values
        ]
        parts.append(
            f"<details><summary>all measured values ({len(rows)})</summary>"
            + html_table(["quantity", "paper", "this run"], rows)
            + "</details>"
        )
    if entry.get("notes"):
        parts.append(f"<h4>Notes</h4><p>{esc(entry['notes'])}</p>")
    if entry["stages"]:
        rows = [
            [
                f"<td><code>{esc(s['stage'])}</code></td>",
                f"<td>{'reused' if s['cached'] else 'built'}</td>",
                cell(round(s["seconds"], 2)),
            ]
            for s in entry["stages"]
        ]
        parts.append(
            "<details><summary>stages</summary>"
            + html_table(["stage", "", "seconds"], rows)
            + "</details>"
        )
    parts.append("</article>")
    return "\n".join(parts)
