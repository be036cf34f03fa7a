"""The markup pieces of the HTML report: escaped text, cells, tables and the targets' marks.

Shared by the page (:mod:`~anticipation.experiments.driver.report_html`) and each experiment's
article in it (:mod:`~anticipation.experiments.driver.report_html_entry`).
"""

from __future__ import annotations

import html
from collections.abc import Mapping, Sequence
from typing import Any

from anticipation.experiments.driver.report_format import UNCLIPPED, format_value, is_number

__all__ = ["badge", "cell", "esc", "html_table"]


def esc(text: Any) -> str:
    """``text`` as HTML text or attribute value (quotes escaped too)."""
    return html.escape(str(text), quote=True)


def cell(value: Any, max_len: int = UNCLIPPED) -> str:
    """A ``<td>`` of a JSON value (:func:`format_value`; numbers right-aligned)."""
    cls = ' class="num"' if is_number(value) else ""
    return f"<td{cls}>{esc(format_value(value, max_len))}</td>"


def html_table(header: Sequence[str] | None, rows: Sequence[Sequence[str]]) -> str:
    """A ``<table>`` of rows of ready cells, with ``header`` (escaped) unless it is ``None``."""
    body = "".join("<tr>" + "".join(row) + "</tr>" for row in rows)
    if header is None:
        return f"<table><tbody>{body}</tbody></table>"
    head = "".join(f"<th>{esc(h)}</th>" for h in header)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def badge(target: Mapping[str, Any]) -> str:
    """A target's ``MET`` or ``MISSED`` mark, followed by its caveat where it has one."""
    mark = (
        '<span class="met">MET</span>'
        if target["meets_target"]
        else '<span class="missed">MISSED</span>'
    )
    caveat = target.get("caveat") or ""
    return mark + (f' <span class="caveat">{esc(caveat)}</span>' if caveat else "")
