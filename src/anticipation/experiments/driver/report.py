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

The module is the report's front: the formatting (:mod:`~anticipation.experiments.driver.
report_format`), the targets' rows and marks (:mod:`~anticipation.experiments.driver.
report_targets`), the HTML (:mod:`~anticipation.experiments.driver.report_html`) and the Markdown
(:mod:`~anticipation.experiments.driver.report_markdown`) live in their own modules; their public
names are importable from here.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from anticipation._atomic import write_text_atomic
from anticipation.experiments.driver.report_format import (
    PAPER_SUFFIX,
    PAPER_TITLES,
    derived_rows,
    format_value,
    module_paper,
    table_columns,
)
from anticipation.experiments.driver.report_html import render_html
from anticipation.experiments.driver.report_markdown import render_markdown
from anticipation.experiments.driver.report_targets import is_reproduction, targets_status

__all__ = [
    "PAPER_SUFFIX",
    "PAPER_TITLES",
    "derived_rows",
    "format_value",
    "is_reproduction",
    "module_paper",
    "render_from_results",
    "render_html",
    "render_markdown",
    "table_columns",
    "targets_status",
    "write_report",
]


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
