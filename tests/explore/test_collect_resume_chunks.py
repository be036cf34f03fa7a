"""collect's resume never trusts a damaged chunk (issue 20).

The probes: a truncated chunk in ``OUT.partial/`` failed every later run; a zeroed but valid
chunk entered the dataset with a fresh content hash. Chunks are now checksummed when written
and verified on resume; a bad one is collected again, and the result equals an uninterrupted
run bit for bit.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from anticipation.explore._checkpoints import ChunkStore
from anticipation.explore.dataset import load_dataset
from anticipation.explore.protocols import P2TestExploration
from anticipation.world.omnicam import OmniCamera

FIELDS = ("frames", "frame_pose", "src", "dst", "commands", "executed", "sequence", "step")


@pytest.fixture(scope="module")
def protocol():
    return P2TestExploration(series=3, chunk_series=1, camera=OmniCamera())


@pytest.fixture(scope="module")
def uninterrupted(protocol):
    return protocol.run(7, progress=False)


def interrupted(protocol, out, monkeypatch, stop_at=3):
    """Collect into ``out`` until chunk ``stop_at`` (1-based call) raises KeyboardInterrupt."""
    real = P2TestExploration._run_chunk
    calls = {"n": 0}

    def flaky(self, *a, **k):
        calls["n"] += 1
        if calls["n"] == stop_at:
            raise KeyboardInterrupt
        return real(self, *a, **k)

    monkeypatch.setattr(P2TestExploration, "_run_chunk", flaky)
    with pytest.raises(KeyboardInterrupt):
        protocol.collect(out, 7, progress=False)
    monkeypatch.setattr(P2TestExploration, "_run_chunk", real)
    partial = out.with_name(out.name + ".partial")
    return partial, calls


def counting(monkeypatch):
    real = P2TestExploration._run_chunk
    calls = {"n": 0}

    def counted(self, *a, **k):
        calls["n"] += 1
        return real(self, *a, **k)

    monkeypatch.setattr(P2TestExploration, "_run_chunk", counted)
    return calls


def assert_identical(path, expected):
    got = load_dataset(path)
    assert got.content_hash == expected.content_hash
    for name in FIELDS:
        a, b = getattr(got, name), getattr(expected, name)
        assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True), name


def zeroed(path):
    with np.load(path) as z:
        arrays = {n: np.zeros_like(z[n]) for n in z.files}
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)


def truncated(path):
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 2])


def test_damaged_chunks_are_recollected_and_the_result_is_identical(
    protocol, uninterrupted, tmp_path, monkeypatch
):
    out = tmp_path / "test.h5"
    partial, _ = interrupted(protocol, out, monkeypatch)
    run = json.loads((partial / "run.json").read_text())
    assert sorted(run["chunks"]) == ["chunk-0000.npz", "chunk-0001.npz"]
    truncated(partial / "chunk-0000.npz")
    zeroed(partial / "chunk-0001.npz")
    calls = counting(monkeypatch)
    protocol.collect(out, 7, progress=False)
    assert calls["n"] == 3  # both damaged chunks and the unfinished chunk 2
    assert not partial.exists()
    assert_identical(out, uninterrupted)


def test_a_chunk_without_its_checksum_is_recollected(
    protocol, uninterrupted, tmp_path, monkeypatch
):
    """A kill after the chunk was renamed but before its checksum was recorded."""
    out = tmp_path / "test.h5"
    partial, _ = interrupted(protocol, out, monkeypatch)
    run = json.loads((partial / "run.json").read_text())
    del run["chunks"]["chunk-0001.npz"]
    (partial / "run.json").write_text(json.dumps(run))
    calls = counting(monkeypatch)
    protocol.collect(out, 7, progress=False)
    assert calls["n"] == 2  # chunk 1 (no checksum) and chunk 2; the intact chunk 0 is reused
    assert_identical(out, uninterrupted)


def test_chunk_store_refuses_foreign_and_malformed_files(tmp_path):
    store = ChunkStore(tmp_path / "p", "key-a")
    arrays = {n: np.arange(3) for n in FIELDS}
    store.save(0, arrays)
    assert np.array_equal(ChunkStore(tmp_path / "p", "key-a").load(0)["src"], np.arange(3))
    with open(store.chunk_path(1), "wb") as fh:  # a valid npz nobody recorded
        np.savez(fh, **arrays)
    assert ChunkStore(tmp_path / "p", "key-a").load(1) is None
    assert not store.chunk_path(1).exists()
    (tmp_path / "p" / "run.json").write_text("[" * 50_000)  # unreadable: start afresh
    fresh = ChunkStore(tmp_path / "p", "key-a")
    assert fresh.load(0) is None and sorted(x.name for x in fresh.path.iterdir()) == ["run.json"]
    assert ChunkStore(tmp_path / "p", "key-b").checksums == {}
