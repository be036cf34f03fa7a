"""Collection checkpoints: finished chunks kept on disk, checksummed, verified before reuse.

An interrupted ``collect`` resumes from ``OUT.partial/``, which holds one ``chunk-KKKK.npz`` per
finished chunk and ``run.json``: the run's key (a fingerprint of the parameters and seed) and the
SHA-256 of every chunk file. A chunk is written atomically first and its checksum recorded
after it (``run.json`` rewritten atomically), so a kill between the two leaves a chunk without a
checksum, which is recomputed. On resume a chunk is reused only if its checksum is recorded and
matches and it loads as the arrays a chunk holds; anything else (truncated, zeroed, replaced,
unreadable) is deleted and collected again from its own child seed, so the result still equals
an uninterrupted run bit for bit and a damaged chunk never makes every later run fail.

Nothing is unpickled (``np.load`` with ``allow_pickle=False``).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import shutil
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from anticipation._atomic import atomic_path, write_text_atomic

RUN_FILE = "run.json"
CHUNK_ARRAYS = frozenset({"frames", "frame_pose", "src", "dst", "commands", "executed"})
"""Arrays every chunk file holds (besides its counters); a file without them is not a chunk."""


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while block := fh.read(1 << 20):
            h.update(block)
    return h.hexdigest()


class ChunkStore:
    """The finished chunks of one collection run in directory ``path``.

    Args:
        path: the checkpoint directory (created; emptied when it belongs to another run).
        key: fingerprint of the run (parameters, seed, library version).
    """

    def __init__(self, path: str | Path, key: str) -> None:
        self.path = Path(path)
        self.key = key
        self.checksums: dict[str, str] = {}
        tag = self.path / RUN_FILE
        if self.path.exists():
            try:
                run = json.loads(tag.read_text("utf-8"))
                same = isinstance(run, dict) and run.get("key") == key
            except (OSError, ValueError, RecursionError):
                same = False
            if not same:
                shutil.rmtree(self.path)
            else:
                sums = run.get("chunks")
                if isinstance(sums, dict):
                    self.checksums = {
                        k: v for k, v in sums.items() if isinstance(k, str) and isinstance(v, str)
                    }
        self.path.mkdir(parents=True, exist_ok=True)
        if not tag.exists():
            self._write_run()

    def chunk_path(self, k: int) -> Path:
        """The file of chunk ``k``."""
        return self.path / f"chunk-{k:04d}.npz"

    def _write_run(self) -> None:
        text = json.dumps({"key": self.key, "chunks": self.checksums}, sort_keys=True)
        write_text_atomic(self.path / RUN_FILE, text)

    def load(self, k: int) -> dict[str, np.ndarray] | None:
        """Chunk ``k``'s arrays if a verified copy exists, else ``None`` (a bad copy is removed)."""
        path = self.chunk_path(k)
        if not path.exists():
            return None
        arrays = None
        try:
            if self.checksums.get(path.name) == _sha256(path):
                with np.load(path, allow_pickle=False) as z:
                    arrays = {n: z[n] for n in z.files}
                if not CHUNK_ARRAYS <= set(arrays):
                    arrays = None
        except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile):
            arrays = None
        if arrays is None:
            self.discard(k)
        return arrays

    def discard(self, k: int) -> None:
        """Forget chunk ``k`` (its file and checksum) so that it is collected again."""
        path = self.chunk_path(k)
        with contextlib.suppress(FileNotFoundError):
            path.unlink()
        if self.checksums.pop(path.name, None) is not None:
            self._write_run()

    def save(self, k: int, arrays: dict[str, Any]) -> None:
        """Write chunk ``k`` atomically, then record its checksum (atomically, after it)."""
        path = self.chunk_path(k)
        with atomic_path(path, suffix=".npz") as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, **arrays)
            digest = _sha256(tmp)
        self.checksums[path.name] = digest
        self._write_run()
