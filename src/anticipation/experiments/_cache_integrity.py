"""The integrity of cached artifacts: the ``.complete`` marker, its digests, and removal.

Each finished artifact of :meth:`anticipation.experiments.context.RunContext.artifact` carries a
``.complete`` marker (:data:`COMPLETE`) with the size and SHA-256 of its files
(:func:`_file_digests`), so a damaged cache is noticed (:func:`artifact_problem`), reported
(:class:`CacheWarning`) and removed (:func:`_remove_tree`) to be built again instead of silently
reused. The public names are public in :mod:`anticipation.experiments.context` (and
:mod:`anticipation.experiments.base`).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path
from typing import Any

__all__ = ["COMPLETE", "CacheWarning", "artifact_problem"]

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
