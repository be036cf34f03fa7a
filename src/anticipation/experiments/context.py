"""What an experiment gets to run with: seeds, figure paths, an executor and the artifact cache.

:class:`RunContext` is handed to every experiment's ``run``. Its cache (:meth:`RunContext.
artifact`) keys each stage by content (stage name, parameters, seed, scale, library version), so
a second run reuses what is valid and a changed parameter rebuilds exactly what depends on it;
each finished artifact carries a ``.complete`` marker with the size and SHA-256 of its files, so
a damaged cache is noticed (:func:`artifact_problem`), reported (:class:`CacheWarning`) and
rebuilt instead of silently reused. Seeds derive from the run's seed and a task's key
(:func:`derive_seed`), never from the order of execution, so every executor gives the same numbers.

The records an experiment returns (targets, figures, results) and the registry are in
:mod:`anticipation.experiments.base`, which re-exports everything here; this module imports
nothing from it, so the two never form an import cycle.
"""

from __future__ import annotations

import hashlib
import json
import math
import numbers
import os
import shutil
import warnings
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from anticipation import __version__
from anticipation._atomic import atomic_dir, atomic_path, file_lock
from anticipation.errors import ConfigError
from anticipation.scales import SCALES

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

# ------------------------------------------------------------------------ validation


def config_error(where: str, field: str, value: Any, allowed: str) -> ConfigError:
    """The :class:`ConfigError` for a bad option, in the library's one message form.

    The form is ``<where>: <field> <value!r>; allowed: <range>``, as in
    :meth:`anticipation.experiments.config.ExperimentConfig.for_scale`, so that every message
    names the place, the field, the bad value and what is allowed.

    Example:
        >>> str(config_error("reproduce", "seed", -1, "an integer >= 0"))
        'reproduce: seed -1; allowed: an integer >= 0'
    """
    return ConfigError(f"{where}: {field} {value!r}; allowed: {allowed}")


def check_scale(where: str, scale: Any) -> str:
    """Return ``scale`` if it is one of :data:`anticipation.scales.SCALES`, else raise."""
    if not isinstance(scale, str) or scale not in SCALES:
        raise config_error(where, "scale", scale, f"one of {SCALES}")
    return scale


def check_seed(where: str, seed: Any) -> int:
    """Return ``seed`` as an ``int`` if it is an integer >= 0 (numpy integers too), else raise.

    ``bool`` is refused: ``True`` as a seed is a mistake, not the seed 1.
    """
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise config_error(where, "seed", seed, "an integer >= 0")
    return int(seed)


def check_flag(where: str, field: str, value: Any, *, optional: bool = False) -> bool | None:
    """Return ``value`` if it is a ``bool`` (or ``None`` when ``optional``), else raise."""
    if isinstance(value, bool) or (optional and value is None):
        return value
    raise config_error(where, field, value, "None, True or False" if optional else "True or False")


# -------------------------------------------------------------------------- keys, seeds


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


def _relative_paths(value: Any, root: Path) -> Any:
    """Replace paths inside ``root`` by ``"cache:<relative path>"`` (for location-free keys).

    Both sides are resolved (``Path.resolve``: absolute, symbolic links followed) before they
    are compared. Candidates are ``Path`` objects, absolute path strings, and relative strings
    that name an existing file or directory inside ``root`` (relative strings that name nothing
    there, such as ``"p1"``, stay as they are).
    """
    if isinstance(value, dict):
        return {k: _relative_paths(v, root) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_relative_paths(v, root) for v in value]
    if isinstance(value, Path) or (isinstance(value, str) and value):
        path = Path(value)
        try:
            if isinstance(value, str) and not path.is_absolute() and not path.exists():
                return value
        except (OSError, ValueError):
            return value
        try:
            return "cache:" + path.resolve().relative_to(root.resolve()).as_posix()
        except (ValueError, OSError, RuntimeError):
            return str(value) if isinstance(value, Path) else value
    return value


# -------------------------------------------------------------------- cache integrity

COMPLETE = ".complete"
"""The marker file of a finished artifact: stage, params and every file's size and SHA-256."""


class CacheWarning(UserWarning):
    """A cached artifact failed its check and is being rebuilt (the run goes on)."""


_VERIFIED: dict[str, tuple] = {}
"""Artifact directory -> stat signature of its files when their digests were last checked in
this process (a file whose size, mtime and inode are unchanged is not hashed again)."""


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _file_digests(root: Path) -> dict[str, dict[str, Any]]:
    """``{relative path: {"size", "sha256"}}`` of every regular file under ``root``."""
    out: dict[str, dict[str, Any]] = {}
    for path in sorted(p for p in root.rglob("*") if p.is_file() and not p.is_symlink()):
        rel = path.relative_to(root).as_posix()
        if rel != COMPLETE:
            out[rel] = {"size": path.stat().st_size, "sha256": _sha256(path)}
    return out


def artifact_problem(final: Path) -> str | None:
    """What is wrong with the cached artifact ``final``, or ``None`` when it can be reused.

    ``"missing"`` when it was never built; otherwise a description for the warning (no marker,
    an unreadable marker, a missing, resized or changed file). Markers written before digests
    were recorded (no ``"files"`` field) are trusted as they are.
    """
    marker = final / COMPLETE
    if not os.path.lexists(final):
        return "missing"
    if not marker.is_file():
        return f"no {COMPLETE} marker (an unfinished or foreign directory)"
    try:
        record = json.loads(marker.read_text("utf-8"))
    except (OSError, ValueError) as exc:
        return f"{COMPLETE} is unreadable ({type(exc).__name__})"
    files = record.get("files") if isinstance(record, dict) else None
    if files is None:
        return None if isinstance(record, dict) else f"{COMPLETE} is not a JSON object"
    if not isinstance(files, dict):
        return f"{COMPLETE}: field 'files' is not an object"
    try:
        signature = tuple(
            (rel, st.st_size, st.st_mtime_ns, st.st_ino)
            for rel in sorted(files)
            for st in [(final / rel).stat()]
        )
    except OSError:
        missing = [rel for rel in sorted(files) if not (final / rel).is_file()]
        return f"file {missing[0] if missing else '?'} is missing or unreadable"
    key = str(final.resolve())
    if _VERIFIED.get(key) == signature:
        return None
    for rel, size, _, _ in signature:
        entry = files[rel] if isinstance(files[rel], dict) else {}
        if size != entry.get("size"):
            return f"file {rel} has {size} bytes, {entry.get('size')} were recorded"
        try:
            digest = _sha256(final / rel)
        except OSError as exc:
            return f"file {rel} is unreadable ({exc.strerror or exc})"
        if digest != entry.get("sha256"):
            return f"file {rel} fails its checksum (its content changed since it was built)"
    _VERIFIED[key] = signature
    return None


def _remove_tree(path: Path) -> None:
    """Remove a damaged artifact (a directory, or whatever stands under its name)."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink()
    _VERIFIED.pop(str(path.resolve()), None)
