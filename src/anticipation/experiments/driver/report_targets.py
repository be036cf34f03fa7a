"""The targets of a run as the report leads with them: missed first, then met, each qualified.

A reader of a reproduction wants three things from a target before any figure: was it met,
whose number is it (the paper's own, or a threshold this project set where the paper only shows
a curve), and does the mark need a caveat (met only by a variant beyond the paper, resting on
one training run). This module turns a ``results.json`` document into those rows, and a list of
targets into its tally (reproduction targets counted, software checks named apart); the HTML and
Markdown renderers (:mod:`anticipation.experiments.driver.report`) only format them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = [
    "BASIS_LABELS",
    "TargetRow",
    "basis_label",
    "entry_status",
    "is_reproduction",
    "mark_text",
    "overview",
    "target_text",
    "targets_status",
]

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


def entry_status(entry: Mapping[str, Any]) -> str:
    """An experiment's column of the report's summary: ``FAILED``, ``no targets`` or ``2/3 met``."""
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


def target_text(target: Mapping[str, Any]) -> str:
    """A target's description as the report shows it; software checks are labelled as such."""
    return target["target"] if is_reproduction(target) else f"[software check] {target['target']}"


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
