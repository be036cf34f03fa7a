"""Content keys and seeds of the run context: strict-JSON values, hashes, derived seeds.

:func:`stable_hash` keys a cached artifact by content, :func:`derive_seed` gives each task of a
sweep its seed from the run's seed and the task's key (never from the order of execution), and
:func:`_relative_paths` names paths inside the cache by their place in it, so that keys do not
depend on where the output directory lies. They are public in
:mod:`anticipation.experiments.context` (and :mod:`anticipation.experiments.base`); a change
here changes every cache key or every seeded number (``tests/experiments/test_context.py`` pins
them).
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Any

__all__ = ["derive_seed", "stable_hash"]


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
