"""The contract between experiments and ``anticipation reproduce``.

An experiment is a function ``run(ctx: RunContext) -> ExperimentResult`` registered under an id
(``"p2.fig10"``). It gets data and models through ``ctx.artifact``, which caches every stage by
content: the key is the stage name, its parameters (including the keys of what it depends on)
and the seed, so a second run reuses what is valid and a changed parameter recomputes exactly
what depends on it. Results are plain JSON-able numbers plus figure files.

The reproduce command (``experiments/reproduce.py``) owns the loop over experiments, the timing,
``results.json`` and the report; experiment modules only fill in ``run``.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from anticipation import __version__
from anticipation._atomic import atomic_dir

SCALES = ("tiny", "quick", "paper")
"""``tiny``: the end-to-end test (seconds); ``quick``: the default (minutes on 2 cores);
``paper``: the papers' sizes."""


@dataclass
class Target:
    """One target an issue states, with the measured value and whether it is met.

    Attributes:
        description: the target written out, e.g. ``"mean squared error per sector < 2.4 px² for
            n ≤ 7"``.
        measured: the measured value (a number, or a short JSON-able structure).
        meets: whether the target is met at this run.
        paper: the paper's value where it gives one.
    """

    description: str
    measured: Any
    meets: bool
    paper: Any = None

    def to_json(self) -> dict[str, Any]:
        """Return the JSON form used in ``results.json``."""
        return {
            "target": self.description,
            "measured": _clean(self.measured),
            "paper": _clean(self.paper),
            "meets_target": bool(self.meets),
        }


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


def _clean(value: Any) -> Any:
    """Make ``value`` strict-JSON: numpy scalars to Python, NaN/inf to ``None``."""
    try:
        import numpy as np

        if isinstance(value, np.generic):
            value = value.item()
        elif isinstance(value, np.ndarray):
            value = value.tolist()
    except ImportError:  # pragma: no cover
        pass
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    return value


def stable_hash(obj: Any) -> str:
    """A short content hash of a JSON-able object (sorted keys), for cache keys."""
    blob = json.dumps(_clean(obj), sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


@dataclass
class RunContext:
    """What an experiment gets from the reproduce command.

    Attributes:
        out_dir: the run's output directory (figures go under ``out_dir / "figures"``).
        scale: one of :data:`SCALES`.
        seed: the run's seed; every random choice derives from it.
        executor: where independent runs go (a process pool or a Dask executor); ``None`` runs
            them in this process. Results must not depend on which executor ran them.
        cache_dir: where stage artifacts live (default ``out_dir / "cache"``).
    """

    out_dir: Path
    scale: str = "quick"
    seed: int = 0
    executor: Executor | None = None
    cache_dir: Path | None = None

    def __post_init__(self) -> None:
        self.out_dir = Path(self.out_dir)
        if self.cache_dir is None:
            self.cache_dir = self.out_dir / "cache"
        self.cache_dir = Path(self.cache_dir)

    @property
    def figures_dir(self) -> Path:
        """Directory for figure files (created on first use)."""
        path = self.out_dir / "figures"
        path.mkdir(parents=True, exist_ok=True)
        return path

    def figure_path(self, name: str) -> tuple[Path, str]:
        """Return ``(absolute path, path relative to out_dir)`` for a figure file ``name``."""
        path = self.figures_dir / name
        return path, str(path.relative_to(self.out_dir))

    def artifact(self, stage: str, params: dict[str, Any], build: Callable[[Path], None]) -> Path:
        """Return the cached directory of ``stage`` for ``params``, building it if needed.

        ``build(tmp_dir)`` writes the stage's files into a temporary directory, which is renamed
        into place only when ``build`` returns, so an interrupted build leaves nothing behind and
        the next run starts that stage again. The key covers ``stage``, ``params``, the seed, the
        scale and the library version; pass upstream artifacts' paths (their names contain their
        keys) in ``params`` to make the dependency explicit.

        Returns:
            The artifact directory ``cache_dir / f"{stage}-{key}"``.
        """
        key = stable_hash(
            {"stage": stage, "params": params, "seed": self.seed, "version": __version__}
        )
        final = self.cache_dir / f"{stage}-{key}"
        if (final / ".complete").is_file():
            return final
        with atomic_dir(final) as tmp:
            build(tmp)
            (tmp / ".complete").write_text(
                json.dumps({"stage": stage, "params": _clean(params)}, default=str), "utf-8"
            )
        return final

    def map(self, fn: Callable[..., Any], *iterables: Any) -> list[Any]:
        """Run ``fn`` over ``iterables`` on the executor (or in-process) and keep their order.

        ``fn`` must be a module-level function (it may be sent to other processes or machines).
        """
        if self.executor is None:
            return list(map(fn, *iterables))
        return list(self.executor.map(fn, *iterables))


@dataclass(frozen=True)
class Experiment:
    """A registered experiment: id, the paper it belongs to, and its ``run`` function."""

    id: str
    paper: str
    title: str
    run: Callable[[RunContext], ExperimentResult]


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
