"""What an experiment gets to run with: seeds, figure paths, an executor and the artifact cache.

:class:`RunContext` is handed to every experiment's ``run``. Its cache (:meth:`RunContext.
artifact`) keys each stage by content (stage name, parameters, seed, scale, library version), so
a second run reuses what is valid and a changed parameter rebuilds exactly what depends on it;
each finished artifact carries a ``.complete`` marker with the size and SHA-256 of its files, so
a damaged cache is noticed (:func:`artifact_problem`), reported (:class:`CacheWarning`) and
rebuilt instead of silently reused. Seeds derive from the run's seed and a task's key
(:func:`derive_seed`), never from the order of execution, so every executor gives the same numbers.

The pieces live in private modules, and their public names are importable from here: the option
checks (:func:`config_error`, :func:`check_scale`, ...) in ``experiments/_checks.py``, the keys
and seeds (:func:`stable_hash`, :func:`derive_seed`) in ``experiments/_keys.py``, and the
integrity of cached artifacts (:func:`artifact_problem`, :data:`COMPLETE`, :class:`CacheWarning`)
in ``experiments/_cache_integrity.py``.

The records an experiment returns (targets, figures, results) and the registry are in
:mod:`anticipation.experiments.base`, which re-exports everything here; this module imports
nothing from it, so the two never form an import cycle.
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from anticipation import __version__
from anticipation._atomic import atomic_dir, atomic_path, file_lock
from anticipation.experiments._cache_integrity import (
    COMPLETE,
    CacheWarning,
    _file_digests,
    _remove_tree,
    artifact_problem,
)
from anticipation.experiments._checks import check_flag, check_scale, check_seed, config_error
from anticipation.experiments._keys import _clean, _relative_paths, derive_seed, stable_hash

__all__ = [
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


# --------------------------------------------------------------------------- the context


@dataclass
class RunContext:
    """What an experiment gets from the reproduce command.

    Attributes:
        out_dir: the run's output directory (figures go under ``out_dir / "figures"``).
        scale: one of :data:`anticipation.scales.SCALES`.
        seed: the run's seed (an integer >= 0); every random choice derives from it.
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

    Raises:
        ConfigError: a bad ``out_dir``, ``cache_dir``, ``scale``, ``seed``, ``progress`` or
            ``forward_model`` (see :func:`config_error` for the message form).
    """

    out_dir: Path
    scale: str = "quick"
    seed: int = 0
    executor: Executor | None = None
    cache_dir: Path | None = None
    progress: bool | None = None
    forward_model: str = "p1"

    def __post_init__(self) -> None:
        where = type(self).__name__
        for name in ("out_dir", "cache_dir"):
            value = getattr(self, name)
            if not isinstance(value, str | os.PathLike) and not (
                name == "cache_dir" and value is None
            ):
                raise config_error(where, name, value, "a path (str or os.PathLike)")
        check_scale(where, self.scale)
        self.seed = check_seed(where, self.seed)
        check_flag(where, "progress", self.progress, optional=True)
        if self.forward_model != "p1":  # the default needs no import of the model registry
            from anticipation.models.registry import FORWARD_MODEL_NAMES

            if self.forward_model not in FORWARD_MODEL_NAMES:
                allowed = f"one of {tuple(FORWARD_MODEL_NAMES)}"
                raise config_error(where, "forward_model", self.forward_model, allowed)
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

        The ``.complete`` marker records the size and SHA-256 of every file. An artifact whose
        files no longer match (a flipped bit, a truncated or deleted file, an unreadable marker)
        is reported with a :class:`CacheWarning`, removed and built again, so a damaged cache
        heals itself instead of failing every run. Several processes asking for the same
        artifact take turns (a lock beside it): one builds, the others reuse its result.

        Returns:
            The artifact directory ``cache_dir / f"{stage}-{key}"``.
        """
        key = self.artifact_key(stage, params)
        final = self.cache_dir / f"{stage}-{key}"
        if artifact_problem(final) is None:
            return final
        with file_lock(final):  # one builder at a time; the others find it complete
            problem = artifact_problem(final)
            if problem is None:
                return final
            if os.path.lexists(final):
                warnings.warn(
                    f"cached artifact {final}: {problem}; removing it and building it again",
                    CacheWarning,
                    stacklevel=2,
                )
                _remove_tree(final)
            with atomic_dir(final, exist_ok_if_complete=True) as tmp:
                build(tmp)
                record = {"stage": stage, "params": _clean(params), "files": _file_digests(tmp)}
                (tmp / COMPLETE).write_text(json.dumps(record, default=str), "utf-8")
        return final

    def is_cached(self, stage: str, params: dict[str, Any]) -> bool:
        """Whether :meth:`artifact` would reuse a valid cached directory (nothing is built)."""
        return (
            artifact_problem(self.cache_dir / f"{stage}-{self.artifact_key(stage, params)}") is None
        )

    def artifact_key(self, stage: str, params: dict[str, Any]) -> str:
        """The cache key of ``stage`` for ``params`` (see :meth:`artifact`).

        Paths inside :attr:`cache_dir` (upstream artifacts) enter the key by their name
        relative to the cache, so a cache keeps its keys when the output directory moves and
        however ``--out`` was spelled (relative or absolute, ``./x`` or ``x``, through a
        symbolic link).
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
