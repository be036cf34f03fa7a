"""The report as one HTML page that opens offline: no scripts and no external resources.

Figures are relative links to ``figures/`` beside the page (GIFs of mental simulations animate
in any browser). The content and its order are the report's (:mod:`~anticipation.experiments.
driver.report`); this module only writes them as HTML: the page (header, overview, summary,
the papers' sections, timings), each experiment's article
(:mod:`~anticipation.experiments.driver.report_html_entry`) and the markup pieces both use
(:mod:`~anticipation.experiments.driver.report_html_markup`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from anticipation.experiments.driver.report_format import (
    PAPER_TITLES,
    derived_rows,
    entries_of,
    module_paper,
    papers_of,
    run_lines,
)
from anticipation.experiments.driver.report_html_entry import html_entry
from anticipation.experiments.driver.report_html_markup import badge, cell, esc, html_table
from anticipation.experiments.driver.report_targets import (
    TargetRow,
    basis_label,
    entry_status,
    overview,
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


def _html_overview(results: Mapping[str, Any]) -> str:
    """The targets at a glance: missed (with their values), then met, each qualified."""
    missed, met = overview(results)

    def rows(items: list[TargetRow]) -> list[list[str]]:
        return [
            [
                f'<td><a href="#{esc(r.experiment)}"><code>{esc(r.experiment)}</code></a></td>',
                f"<td>{esc(r.target['target'])}</td>",
                f"<td>{esc(basis_label(r.target))}</td>",
                cell(r.target["paper"]),
                cell(r.target["measured"]),
                f"<td>{badge(r.target)}</td>",
            ]
            for r in items
        ]

    header = ["experiment", "target", "threshold", "paper", "measured", ""]
    out = ['<section id="targets"><h2>Reproduction targets</h2>']
    out.append(f"<h3>Missed ({len(missed)})</h3>")
    out.append(html_table(header, rows(missed)) if missed else "<p>None.</p>")
    out.append(f"<h3>Met ({len(met)})</h3>")
    out.append(html_table(header, rows(met)) if met else "<p>None.</p>")
    out.append("</section>")
    return "\n".join(out)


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
        f"<title>anticipation: reproduction at the {esc(scale)} scale</title>",
        f"<style>{_CSS}</style></head><body>",
        "<h1>Perception by mental simulation: reproduction report</h1>",
        "<p>Every experiment of the three papers, run in the simulated worlds from exploration "
        "to judgment; each measured number stands beside the paper's. Machine-readable: "
        '<a href="results.json">results.json</a>.</p>',
        html_table(
            None,
            [[f"<th>{esc(k)}</th>", f"<td>{esc(v)}</td>"] for k, v in run_lines(results)],
        ),
    ]
    if papers:
        out.append(
            "<nav>"
            + "".join(f'<a href="#{p}">{esc(PAPER_TITLES[p].split(" — ")[0])}</a>' for p in papers)
            + '<a href="#timings">timings</a></nav>'
        )
    out.append(_html_overview(results))
    rows = [
        [
            f'<td><a href="#{esc(i)}"><code>{esc(i)}</code></a></td>',
            f"<td>{esc(e['title'])}</td>",
            f"<td>{esc(entry_status(e))}</td>",
            cell(round(e["seconds"], 1)),
        ]
        for i, e in results["experiments"].items()
    ]
    if rows:
        out.append(
            "<h2>Summary</h2>" + html_table(["id", "experiment", "targets", "seconds"], rows)
        )
    for paper in papers:
        out.append(f'<section class="paper" id="{paper}"><h2>{esc(PAPER_TITLES[paper])}</h2>')
        for error in results["import_errors"]:
            if module_paper(error["module"]) == paper:
                out.append(
                    f'<div class="failed"><strong>FAILED to import</strong> '
                    f"<code>{esc(error['module'])}</code>: <code>{esc(error['error'])}</code>"
                    f"<details><summary>traceback</summary><pre>{esc(error['traceback'])}"
                    "</pre></details></div>"
                )
        for exp_id, entry in entries_of(results, paper):
            out.append(html_entry(exp_id, entry, scale))
        derived = derived_rows(results) if paper == "p1" else []
        if derived:
            rows = [[f"<td>{esc(k)}</td>", cell(p), cell(v)] for k, p, v in derived]
            out.append(
                "<article><h3>Across experiments</h3>"
                + html_table(["quantity", "paper", "this run"], rows)
                + "</article>"
            )
        out.append("</section>")
    seconds = results["seconds"]
    rows = [["<td>discover experiments</td>", cell(seconds["discover"])]]
    rows += [
        [f"<td>stage <code>{esc(k)}</code></td>", cell(v)] for k, v in seconds["stages"].items()
    ]
    rows += [
        [f"<td>experiment <code>{esc(k)}</code></td>", cell(v)]
        for k, v in seconds["experiments"].items()
    ]
    rows += [
        ["<td>report</td>", cell(seconds["report"])],
        ["<th>total</th>", cell(seconds["total"])],
    ]
    out.append(
        '<section id="timings"><h2>Timings</h2><p>Wall time in seconds. A stage\'s time excludes '
        "the stages built inside it; an experiment's time includes its stages.</p>"
        + html_table(["", "seconds"], rows)
        + "</section>"
    )
    out.append("</body></html>")
    return "\n".join(out) + "\n"
