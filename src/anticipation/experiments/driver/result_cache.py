"""Stored results of finished experiments, and when they may be reused.

Beside the stage cache of :meth:`~anticipation.experiments.context.RunContext.artifact`, each
finished experiment's ``results.json`` entry is stored under
``OUT/cache/results/ID-KEY.json``. The key covers the id, scale, seed, library version and the
code fingerprint of the experiment (:func:`~anticipation.experiments.driver.fingerprint.
code_fingerprint`: its module and every ``anticipation`` module it imports), so a second run
reuses the entry while that code is unchanged and its figure files still exist, and editing a
module the experiment uses reruns it (its stages stay cached unless their parameters changed).
Only entries of experiments that ran without an error are stored.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from anticipation import __version__
from anticipation._atomic import write_text_atomic
from anticipation.experiments.base import Experiment, stable_hash
from anticipation.experiments.driver.fingerprint import code_fingerprint

__all__ = ["RESULTS_DIR", "load_stored", "result_key", "store_result", "stored_path"]

RESULTS_DIR = "results"
"""Sub-directory of the cache that holds the stored results."""


def result_key(experiment: Experiment, scale: str, seed: int) -> str:
    """The key of ``experiment``'s stored result at ``scale`` and ``seed`` (16 hex digits)."""
    return stable_hash(
        {
            "id": experiment.id,
            "scale": scale,
            "seed": seed,
            "version": __version__,
            "code": code_fingerprint(experiment.run),
        }
    )


def stored_path(cache_dir: Path, experiment_id: str, key: str) -> Path:
    """Where the result of ``experiment_id`` with ``key`` is stored."""
    return cache_dir / RESULTS_DIR / f"{experiment_id}-{key}.json"


def load_stored(path: Path, out_dir: Path) -> dict[str, Any] | None:
    """The stored ``{"key", "entry"}`` at ``path`` if it can be reused, else ``None``.

    It can be reused when it is readable JSON, its entry is of an experiment that ran
    (``status`` ``"ok"``) and every figure file it names still exists under ``out_dir``.
    """
    try:
        stored = json.loads(path.read_text("utf-8"))
    except (OSError, ValueError):
        return None
    entry = stored.get("entry") if isinstance(stored, dict) else None
    if not isinstance(entry, dict) or entry.get("status") != "ok":
        return None
    if not all((out_dir / f["path"]).is_file() for f in entry.get("figures", [])):
        return None
    return stored


def store_result(path: Path, key: str, entry: dict[str, Any]) -> None:
    """Store a finished experiment's ``entry`` at ``path`` (atomically).

    Its stages are stored as cached and taking no time: that is what a run reusing the entry
    does with them.
    """
    stored_entry = {
        **entry,
        "stages": [{**s, "cached": True, "seconds": 0.0} for s in entry["stages"]],
    }
    write_text_atomic(path, json.dumps({"key": key, "entry": stored_entry}, allow_nan=False))
