"""The targets of a run as the report leads with them: missed first, then met, each qualified.

A reader of a reproduction wants three things from a target before any figure: was it met,
whose number is it (the paper's own, or a threshold this project set where the paper only shows
a curve), and does the mark need a caveat (met only by a variant beyond the paper, resting on
one training run). This module turns a ``results.json`` document into those rows; the HTML and
Markdown renderers (:mod:`anticipation.experiments.driver.report`) only format them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["BASIS_LABELS", "TargetRow", "basis_label", "mark_text", "overview"]

BASIS_LABELS = {"paper": "paper's number", "project": "project's threshold"}
"""How the report names a target's ``basis`` (see ``experiments.base.Target``)."""


def basis_label(target: Mapping[str, Any]) -> str:
    """``"paper's number"`` or ``"project's threshold"`` (older files without a basis: project).

    Example:
        >>> basis_label({"basis": "paper"}), basis_label({})
        ("paper's number", "project's threshold")
    """
    return BASIS_LABELS[target.get("basis", "project")]


def mark_text(target: Mapping[str, Any]) -> str:
    """``MET`` / ``MISSED``, followed by the caveat where the target carries one.

    Example:
        >>> mark_text({"meets_target": True, "caveat": "rests on one training run"})
        'MET (rests on one training run)'
    """
    mark = "MET" if target["meets_target"] else "MISSED"
    caveat = target.get("caveat") or ""
    return f"{mark} ({caveat})" if caveat else mark


@dataclass(frozen=True)
class TargetRow:
    """One reproduction target of the run, with the experiment it belongs to."""

    experiment: str
    target: Mapping[str, Any]


def overview(results: Mapping[str, Any]) -> tuple[list[TargetRow], list[TargetRow]]:
    """``(missed, met)``: every reproduction target of the run, in experiment order.

    Software checks (targets of kind ``"software"``) are left out: they test the code, not the
    papers, and the report lists them with their experiment. A failed experiment has no
    targets; it is listed in the report's summary instead.
    """
    missed: list[TargetRow] = []
    met: list[TargetRow] = []
    for exp_id, entry in (results.get("experiments") or {}).items():
        for target in entry.get("targets") or []:
            if target.get("kind", "reproduction") != "reproduction":
                continue
            (met if target["meets_target"] else missed).append(TargetRow(exp_id, target))
    return missed, met
