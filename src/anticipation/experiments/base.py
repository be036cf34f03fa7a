"""The contract between experiments and ``anticipation reproduce``: the records and the registry.

An experiment is a function ``run(ctx: RunContext) -> ExperimentResult`` registered under an id
(``"p2.fig10"``). It gets data and models through ``ctx.artifact``, which caches every stage by
content (:mod:`anticipation.experiments.context`: the run context, its seeds and the artifact
cache with its integrity checks). What it returns is described here: plain JSON-able numbers
(:class:`ExperimentResult`), the targets the issues state (:class:`Target`) and figure files
(:class:`Figure`).

Every public name of :mod:`~anticipation.experiments.context` is re-exported here, so
experiment code imports its whole contract from this one module (``from
anticipation.experiments.base import RunContext, Target, ...``); so is the private
``_relative_paths``, which tests of the cache keys import from here.

The reproduce command (``experiments/driver/``) owns the loop over experiments, the timing,
``results.json`` and the report; experiment modules only fill in ``run``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from anticipation.experiments.context import (
    COMPLETE,
    CacheWarning,
    RunContext,
    _clean,
    artifact_problem,
    check_flag,
    check_scale,
    check_seed,
    config_error,
    derive_seed,
    stable_hash,
)
from anticipation.experiments.context import _relative_paths as _relative_paths
from anticipation.experiments.stage_tasks import StageTask

__all__ = [
    # the records and the registry (defined here)
    "TARGET_BASES",
    "TARGET_KINDS",
    "Experiment",
    "ExperimentResult",
    "Figure",
    "StageTask",
    "Target",
    "register",
    "registered",
    # re-exported from anticipation.experiments.context
    "COMPLETE",
    "CacheWarning",
    "RunContext",
    "artifact_problem",
    "check_flag",
    "check_scale",
    "check_seed",
    "config_error",
    "derive_seed",
    "stable_hash",
]

TARGET_KINDS = ("reproduction", "software")
"""Allowed :attr:`Target.kind` values."""

TARGET_BASES = ("paper", "project")
"""Allowed :attr:`Target.basis` values."""


@dataclass
class Target:
    """One target an issue states, with the measured value and whether it is met.

    Attributes:
        description: the target written out, e.g. ``"mean squared error per sector < 2.4 px² for
            n ≤ 7"``.
        measured: the measured value (a number, or a short JSON-able structure).
        meets: whether the target is met at this run.
        paper: the paper's value where it gives one.
        kind: ``"reproduction"`` (default: a paper's result, counted in the report's tally) or
            ``"software"`` (a check of the code, reported apart and never counted).
        basis: where the threshold comes from: ``"paper"`` (the paper's own number or stated
            pattern, e.g. P2's "< 2.4 px²") or ``"project"`` (default: a threshold this project or
            one of its issues set, e.g. "R² ≥ 0.97" for a line the paper only shows).
        caveat: what a reader must know beside the mark, e.g. that the target is met only by a
            variant beyond the paper or rests on a single training run ("" when nothing).
    """

    description: str
    measured: Any
    meets: bool
    paper: Any = None
    kind: str = "reproduction"
    basis: str = "project"
    caveat: str = ""

    def __post_init__(self) -> None:
        if self.kind not in TARGET_KINDS:
            raise ValueError(f"Target.kind {self.kind!r}; allowed: {TARGET_KINDS}")
        if self.basis not in TARGET_BASES:
            raise ValueError(f"Target.basis {self.basis!r}; allowed: {TARGET_BASES}")

    def to_json(self) -> dict[str, Any]:
        """Return the JSON form used in ``results.json``."""
        return {
            "target": self.description,
            "measured": _clean(self.measured),
            "paper": _clean(self.paper),
            "meets_target": bool(self.meets),
            "kind": self.kind,
            "basis": self.basis,
            "caveat": self.caveat,
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Target:
        """Rebuild a target from its :meth:`to_json` form (used by the result cache)."""
        return cls(
            description=data["target"],
            measured=data.get("measured"),
            meets=bool(data["meets_target"]),
            paper=data.get("paper"),
            kind=data.get("kind", "reproduction"),
            basis=data.get("basis", "project"),
            caveat=data.get("caveat", ""),
        )


@dataclass
class Figure:
    """A figure file written by an experiment, with its caption.

    ``path`` is relative to the run's output directory. ``caption`` says what the paper showed and
    what this run shows. Animated image sequences are GIFs.
    """

    path: str
    caption: str


@dataclass
class ExperimentResult:
    """What one experiment measured.

    Attributes:
        id: experiment id, e.g. ``"p1.fig7"``.
        title: one line, e.g. ``"P1 Fig. 7: denoised vs raw rollout of a turn"``.
        values: measured values (JSON-able).
        paper: the paper's values for the same keys where the paper gives them.
        targets: the targets the issues state.
        figures: figures written under the run's output directory.
        tables: name -> list of rows (dicts); shown with the paper's and this run's columns.
        notes: free text for the report (misses explained, scale caveats).
    """

    id: str
    title: str
    values: dict[str, Any] = field(default_factory=dict)
    paper: dict[str, Any] = field(default_factory=dict)
    targets: list[Target] = field(default_factory=list)
    figures: list[Figure] = field(default_factory=list)
    tables: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    notes: str = ""

    def to_json(self) -> dict[str, Any]:
        """Return the JSON form used in ``results.json``."""
        return {
            "title": self.title,
            "values": _clean(self.values),
            "paper": _clean(self.paper),
            "targets": [t.to_json() for t in self.targets],
            "meets_target": all(t.meets for t in self.targets) if self.targets else None,
            "figures": [{"path": f.path, "caption": f.caption} for f in self.figures],
            "tables": _clean(self.tables),
            "notes": self.notes,
        }

    @classmethod
    def from_json(cls, id: str, data: dict[str, Any]) -> ExperimentResult:
        """Rebuild a result from its :meth:`to_json` form (used by the result cache).

        Values come back as their JSON forms (numpy arrays as lists, NaN as ``None``).
        """
        return cls(
            id=id,
            title=data.get("title", id),
            values=dict(data.get("values") or {}),
            paper=dict(data.get("paper") or {}),
            targets=[Target.from_json(t) for t in data.get("targets") or []],
            figures=[Figure(f["path"], f["caption"]) for f in data.get("figures") or []],
            tables=dict(data.get("tables") or {}),
            notes=data.get("notes") or "",
        )


@dataclass(frozen=True)
class Experiment:
    """A registered experiment: id, the paper it belongs to, and its ``run`` function.

    ``stages`` (optional) names the cached training stages ``run`` will ask for, so that the
    driver can build them ahead on its workers (:mod:`~anticipation.experiments.stage_tasks`).
    """

    id: str
    paper: str
    title: str
    run: Callable[[RunContext], ExperimentResult]
    stages: Callable[[RunContext], Sequence[StageTask]] | None = None


_REGISTRY: dict[str, Experiment] = {}


def register(experiment: Experiment) -> Experiment:
    """Add an experiment to the registry (ids must be unique)."""
    if experiment.id in _REGISTRY and _REGISTRY[experiment.id] is not experiment:
        raise ValueError(f"experiment id {experiment.id!r} registered twice")
    _REGISTRY[experiment.id] = experiment
    return experiment


def registered() -> dict[str, Experiment]:
    """Return the registry (experiment modules register themselves on import)."""
    return dict(_REGISTRY)
