"""Which experiments a run runs, and in which order: the ``only`` selectors and the report order.

``only`` names papers (``p1``) and experiment ids (``p2.fig10``), as a list or comma-separated;
a selector that names neither is a :class:`~anticipation.errors.ConfigError` listing what is
allowed. The report order is by paper, then by name with numbers read as numbers, so that
``p2.fig9`` comes before ``p2.fig10``.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping

from anticipation.experiments.base import Experiment
from anticipation.experiments.context import config_error

__all__ = ["PAPERS", "parse_only", "report_order", "select_experiments", "selected_papers"]

PAPERS = ("p1", "p2", "p3")
"""Paper ids, in report order."""

_WHERE = "reproduce"
"""The ``<where>`` of the messages: the selectors are ``reproduce``'s ``only``."""


def select_experiments(
    experiments: Mapping[str, Experiment], only: Iterable[str] | str | None
) -> list[Experiment]:
    """The experiments ``only`` selects, in report order (see :func:`report_order`).

    Args:
        experiments: id -> experiment.
        only: ``None`` (all), or paper ids (``"p1"``) and experiment ids (``"p2.fig10"``), as a
            list or one comma-separated string.

    Raises:
        ConfigError: a selector that is neither a paper nor a registered experiment id.
    """
    ordered = sorted(experiments.values(), key=report_order)
    selectors = parse_only(only)
    if selectors is None:
        return ordered
    for selector in selectors:
        if selector not in PAPERS and selector not in experiments:
            allowed = ", ".join([*PAPERS, *sorted(experiments)])
            raise config_error(
                _WHERE, "only", selector, f"a paper or a registered experiment id: {allowed}"
            )
    return [e for e in ordered if e.paper in selectors or e.id in selectors]


def report_order(experiment: Experiment) -> tuple:
    """Sort key of the report order.

    Paper (P1, P2, P3), then ids without a number first (``p1.onestep``), then by name with
    numbers read as numbers (``p2.fig9``, ``p2.fig10``, ``p2.table1``).
    """
    paper = PAPERS.index(experiment.paper) if experiment.paper in PAPERS else len(PAPERS)
    parts = [p for p in re.split(r"(\d+)", experiment.id.split(".", 1)[-1]) if p]
    natural = tuple((0, int(p), "") if p.isdigit() else (1, 0, p) for p in parts)
    return (paper, any(p.isdigit() for p in parts), natural)


def parse_only(only: Iterable[str] | str | None) -> list[str] | None:
    """The selectors in ``only`` (split at commas, stripped), or ``None`` for all.

    Raises:
        ConfigError: ``only`` is neither ``None``, a ``str`` nor an iterable of ``str``.
    """
    if only is None:
        return None
    if isinstance(only, str):
        items = only.split(",")
    else:
        try:
            parts = list(only)
        except TypeError:
            parts = None
        if parts is None or not all(isinstance(p, str) for p in parts):
            raise config_error(
                _WHERE, "only", only, "None, or paper and experiment ids (a str or a list of str)"
            )
        items = [p for o in parts for p in o.split(",")]
    selectors = [s.strip() for s in items if s.strip()]
    return selectors or None


def selected_papers(selectors: list[str] | None) -> tuple[str, ...]:
    """The papers whose modules the selectors concern (``p2.fig10``: ``p2``); all for ``None``."""
    if selectors is None:
        return PAPERS
    return tuple(sorted({s.split(".")[0] for s in selectors} & set(PAPERS)))
