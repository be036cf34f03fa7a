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
from anticipation._atomic import atomic_dir, atomic_path

SCALES = ("tiny", "quick", "paper")
"""``tiny``: the end-to-end test (seconds); ``quick``: the default (minutes on 2 cores);
``paper``: the papers' sizes."""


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


def derive_seed(seed: int, *key: Any) -> int:
    """A 63-bit seed for one task of a sweep, derived from the run's seed and the task's key.

    The seed depends only on ``seed`` and ``key`` (JSON-able parts such as ``"p2.fig10"``, a
    training-run index, a q value), never on the order in which tasks are created or executed,
    so a sweep gives the same numbers on any executor.

    Example:
        >>> derive_seed(0, "p2.table1", "anneal", 3) == derive_seed(0, "p2.table1", "anneal", 3)
        True
    """
    blob = json.dumps(
        {"seed": int(seed), "key": _clean(list(key))},
        sort_keys=True,
        separators=(",", ":"),
        default=str,
    )
    return int.from_bytes(hashlib.sha256(blob.encode()).digest()[:8], "big") >> 1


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
        progress: tqdm's ``disable`` logic for the experiment's own loops: ``None`` (default)
            shows bars only on a terminal, ``False`` hides them, ``True`` always shows them.
            Pass ``disable=ctx.tqdm_disable`` (or ``progress=ctx.progress``) to your loops.
        forward_model: the forward model P1's experiments simulate with (a short name of
            ``models.registry.FORWARD_MODEL_NAMES``: ``"p1"``, P1's Eq. 1, by default). A
            variant of an experiment for another forward model runs with this set and writes
            its figures with the name as a prefix (:meth:`figure_path`).
    """

    out_dir: Path
    scale: str = "quick"
    seed: int = 0
    executor: Executor | None = None
    cache_dir: Path | None = None
    progress: bool | None = None
    forward_model: str = "p1"

    def __post_init__(self) -> None:
        self.out_dir = Path(self.out_dir)
        if self.cache_dir is None:
            self.cache_dir = self.out_dir / "cache"
        self.cache_dir = Path(self.cache_dir)

    @property
    def tqdm_disable(self) -> bool | None:
        """The ``disable`` argument for ``tqdm`` that follows :attr:`progress`."""
        return None if self.progress is None else not self.progress

    def seed_for(self, *key: Any) -> int:
        """A task's seed derived from the run's seed and ``key`` (see :func:`derive_seed`)."""
        return derive_seed(self.seed, *key)

    @property
    def figures_dir(self) -> Path:
        """Directory for figure files (created on first use)."""
        path = self.out_dir / "figures"
        path.mkdir(parents=True, exist_ok=True)
        return path

    def figure_path(self, name: str) -> tuple[Path, str]:
        """Return ``(absolute path, path relative to out_dir)`` for a figure file ``name``."""
        if self.forward_model != "p1":
            name = f"{self.forward_model}-{name}"
        path = self.figures_dir / name
        return path, str(path.relative_to(self.out_dir))

    def save_figure(self, fig: Any, name: str, dpi: int = 110) -> str:
        """Write ``fig`` to ``figures/name`` atomically, close it and return its relative path.

        The format follows the suffix of ``name`` (``.png`` by default).
        """
        import matplotlib.pyplot as plt

        path, rel = self.figure_path(name)
        fmt = Path(name).suffix.lstrip(".") or "png"
        with atomic_path(path, suffix=Path(name).suffix) as tmp:
            fig.savefig(tmp, dpi=dpi, format=fmt)
        plt.close(fig)
        return rel

    def artifact(self, stage: str, params: dict[str, Any], build: Callable[[Path], None]) -> Path:
        """Return the cached directory of ``stage`` for ``params``, building it if needed.

        ``build(tmp_dir)`` writes the stage's files into a temporary directory, which is renamed
        into place only when ``build`` returns, so an interrupted build leaves nothing behind and
        the next run starts that stage again. The key covers ``stage``, ``params``, the seed, the
        scale and the library version (:meth:`artifact_key`); pass upstream artifacts' paths
        (their names contain their keys) in ``params`` to make the dependency explicit. The key
        does not see code: when a stage's algorithm changes, change a parameter (e.g. a
        ``"v": 2`` entry) so that old artifacts are not reused.

        Returns:
            The artifact directory ``cache_dir / f"{stage}-{key}"``.
        """
        key = self.artifact_key(stage, params)
        final = self.cache_dir / f"{stage}-{key}"
        if (final / ".complete").is_file():
            return final
        with atomic_dir(final) as tmp:
            build(tmp)
            (tmp / ".complete").write_text(
                json.dumps({"stage": stage, "params": _clean(params)}, default=str), "utf-8"
            )
        return final

    def artifact_key(self, stage: str, params: dict[str, Any]) -> str:
        """The cache key of ``stage`` for ``params`` (see :meth:`artifact`).

        Paths inside :attr:`cache_dir` (upstream artifacts) enter the key by their name
        relative to the cache, so a cache keeps its keys when the output directory moves.
        """
        return stable_hash(
            {
                "stage": stage,
                "params": _relative_paths(params, self.cache_dir),
                "seed": self.seed,
                "scale": self.scale,
                "version": __version__,
            }
        )

    def map(self, fn: Callable[..., Any], *iterables: Any, desc: str | None = None) -> list[Any]:
        """Run ``fn`` over ``iterables`` on the executor (or in-process) and keep their order.

        ``fn`` must be a module-level function (it may be sent to other processes or machines).
        Give each task its seed explicitly (:meth:`seed_for`), never from the order of
        execution. ``desc`` labels a progress bar over finished tasks (shown per
        :attr:`progress`). The first task that raised (in input order) re-raises here.
        """
        from anticipation.experiments.sweep import run_map

        return run_map(self.executor, fn, *iterables, desc=desc, progress=self.progress)


def _relative_paths(value: Any, root: Path) -> Any:
    """Replace paths (``Path`` or ``str``) inside ``root`` by ``"cache:<relative path>"``."""
    if isinstance(value, dict):
        return {k: _relative_paths(v, root) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_relative_paths(v, root) for v in value]
    if isinstance(value, Path | str) and (isinstance(value, Path) or value.startswith("/")):
        try:
            return "cache:" + Path(value).resolve().relative_to(root.resolve()).as_posix()
        except (ValueError, OSError):
            return str(value) if isinstance(value, Path) else value
    return value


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
