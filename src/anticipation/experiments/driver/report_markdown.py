"""The report as Markdown, for a repository: GitHub tables, figures as relative links.

The content and its order are the report's (:mod:`~anticipation.experiments.driver.report`);
this module only writes them as Markdown.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any
from urllib.parse import quote

from anticipation.experiments.driver.report_format import (
    PAPER_TITLES,
    UNCLIPPED,
    column_header,
    derived_rows,
    duration,
    entries_of,
    format_value,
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
    mark_text,
    overview,
    target_text,
)

__all__ = ["render_markdown"]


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
                format_value(r.target["paper"], UNCLIPPED),
                format_value(r.target["measured"], UNCLIPPED),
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
            f"**FAILED** after {duration(entry['seconds'])}: `{entry['error']}`\n\n"
            "```\n" + entry["traceback"].rstrip() + "\n```"
        )
    elif entry["cached"]:
        parts.append(
            f"Status: ok, reused from the cache (computed in "
            f"{duration(entry['computed_seconds'])})."
        )
    else:
        parts.append(f"Status: ok, computed in {duration(entry['seconds'])}.")
    if entry["targets"]:
        rows = [
            [
                target_text(t),
                basis_label(t),
                format_value(t["paper"], UNCLIPPED),
                format_value(t["measured"], UNCLIPPED),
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
        body = [[format_value(row.get(c), UNCLIPPED) for c in columns] for row in merged]
        parts.append(
            f"**Table: {name}**\n\n" + _md_table([column_header(c, columns) for c in columns], body)
        )
    values = values_rows(entry)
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
        _md_table(["", ""], [[k, v] for k, v in run_lines(results)]),
        _md_overview(results),
    ]
    if results["experiments"]:
        rows = [
            [f"`{i}`", e["title"], entry_status(e), f"{e['seconds']:.1f}"]
            for i, e in results["experiments"].items()
        ]
        out.append("## Summary\n\n" + _md_table(["id", "experiment", "targets", "seconds"], rows))
    for paper in papers_of(results):
        out.append(f"## {PAPER_TITLES[paper]}")
        for error in results["import_errors"]:
            if module_paper(error["module"]) == paper:
                out.append(
                    f"**FAILED to import** `{error['module']}`: `{error['error']}`\n\n```\n"
                    + error["traceback"].rstrip()
                    + "\n```"
                )
        for exp_id, entry in entries_of(results, paper):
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
