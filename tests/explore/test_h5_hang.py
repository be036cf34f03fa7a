"""A dataset file that hangs HDF5 is refused within a bounded time, never a hang (issue 20).

``data/hang_bitflip_3041.h5`` and ``data/hang_bitflip_3458.h5`` are a 67 kB dataset written by
``save_dataset`` with one bit flipped (bit 3 of byte 3041; one bit of byte 3458), found by the
issue-20 audit's fuzzing: both bytes lie in the global heap that holds the variable-length
string attributes, and reading the ``content_hash`` attribute then spins forever in HDF5's C
code (HDF5 2.0, h5py 3.16), deaf to Ctrl-C and SIGTERM. The loader therefore lets a child
process read the file's metadata first (``explore/_h5_preflight.py``). The command line runs
in a subprocess with a time limit, so a regression fails instead of hanging the suite; the
preflight itself is called in this process (only its child ever opens the file).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from anticipation.errors import ConfigError, DatasetError
from anticipation.explore import _h5_preflight as P
from anticipation.explore.dataset import Dataset, load_dataset, new_metadata, save_dataset

DATA = Path(__file__).parent / "data"
HANGS = [DATA / "hang_bitflip_3041.h5", DATA / "hang_bitflip_3458.h5"]
LIMIT_S = 2
"""The preflight's time limit in these tests (``ANTICIPATION_H5_PREFLIGHT_TIMEOUT``)."""
BOUND_S = 120
"""What a refusal may take at most here: start-up of the command (torch) on a loaded machine."""


def _env(**extra: str) -> dict[str, str]:
    env = {**os.environ, "OMP_NUM_THREADS": "1", P.ENV_TIMEOUT: str(LIMIT_S), **extra}
    env.pop(P.ENV_SWITCH, None)
    return env


@pytest.fixture(autouse=True)
def fresh_memo():
    P.forget()
    yield
    P.forget()


def make() -> Dataset:
    g = np.random.default_rng(0)
    return Dataset(
        frames=g.random((6, 40, 40), dtype=np.float32),
        frame_pose=g.normal(size=(6, 3)),
        src=np.array([0, 1, 2, 3], dtype=np.int64),
        dst=np.array([1, 2, 3, 4], dtype=np.int64),
        commands=np.array([[40, 40], [-40, 40], [0, 0], [40, -40]], dtype=np.float32),
        executed=g.normal(0, 30, size=(4, 2)).astype(np.float32),
        sequence=np.arange(4, dtype=np.int64),
        step=np.ones(4, dtype=np.int64),
        metadata=new_metadata("p1", 3),
    )


def test_the_reproducers_are_the_audited_files():
    for path in HANGS:
        assert path.stat().st_size == 67109 and path.read_bytes()[:8] == b"\x89HDF\r\n\x1a\n"


def test_train_forward_refuses_a_hanging_file_within_the_bound(tmp_path):
    path = HANGS[0]
    command = [sys.executable, "-m", "anticipation", "train", "forward", "--data", str(path)]
    command += ["--out", str(tmp_path / "model"), "--scale", "tiny"]
    start = time.monotonic()
    proc = subprocess.run(command, capture_output=True, text=True, timeout=BOUND_S, env=_env())
    took = time.monotonic() - start
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("anticipation: error: "), proc.stderr
    assert str(path) in lines[0] and "Traceback" not in proc.stderr
    assert f"did not finish within {LIMIT_S} s" in lines[0], lines[0]
    assert not (tmp_path / "model").exists()
    assert took < BOUND_S


def test_the_preflight_refuses_the_other_hanging_file_within_its_limit(monkeypatch):
    # in this process: the preflight never opens the file here, only its child does
    monkeypatch.setenv(P.ENV_TIMEOUT, str(LIMIT_S))
    monkeypatch.delenv(P.ENV_SWITCH, raising=False)
    path = HANGS[1]
    start = time.monotonic()
    with pytest.raises(DatasetError) as info:
        P.preflight(path)
    assert LIMIT_S <= time.monotonic() - start < BOUND_S
    message = str(info.value)
    assert message.startswith(f"{path}: ") and f"did not finish within {LIMIT_S} s" in message
    assert P.ENV_SWITCH in message and P.ENV_TIMEOUT in message  # how to opt out


def test_p3_recordings_get_the_same_preflight(monkeypatch):
    # a P3 recording is read by its own loader: it must refuse a hanging file too (in-process,
    # so a missing preflight would hang this test instead of failing it: the suite's timeout)
    from anticipation.explore.head_recording import load_recording

    monkeypatch.setenv(P.ENV_TIMEOUT, str(LIMIT_S))
    monkeypatch.delenv(P.ENV_SWITCH, raising=False)
    start = time.monotonic()
    with pytest.raises(DatasetError, match=f"did not finish within {LIMIT_S} s"):
        load_recording(HANGS[0])
    assert time.monotonic() - start < BOUND_S


# ------------------------------------------------------------- the mechanism, without HDF5's bug
@pytest.mark.parametrize(
    ("child", "message"),
    [
        ("import time; time.sleep(600)", "did not finish within 0.5 s"),
        (
            "import os, signal; os.kill(os.getpid(), signal.SIGSEGV)",
            "crashed the checking process (SIGSEGV)",
        ),
        ("import sys; sys.stderr.write('boom\\n'); sys.exit(7)", "exit status 7: boom"),
    ],
    ids=["hang", "segfault", "failure"],
)
def test_a_child_that_hangs_crashes_or_fails_refuses_the_file(
    tmp_path, monkeypatch, child, message
):
    path = save_dataset(make(), tmp_path / "d.h5")
    monkeypatch.setattr(P, "_CHILD", child)
    monkeypatch.setenv(P.ENV_TIMEOUT, "0.5")
    monkeypatch.delenv(P.ENV_SWITCH, raising=False)
    start = time.monotonic()
    with pytest.raises(DatasetError) as info:
        load_dataset(path)
    assert time.monotonic() - start < 30
    assert str(info.value).startswith(f"{path}: ") and message in str(info.value)
    assert len(h5py.h5f.get_obj_ids(types=h5py.h5f.OBJ_FILE)) == 0  # never opened here


def test_a_file_that_passed_is_checked_once_per_content(tmp_path, monkeypatch):
    monkeypatch.delenv(P.ENV_SWITCH, raising=False)
    calls = []
    real = P._check

    def counting(path, source, limit):
        calls.append(path)
        return real(path, source, limit)

    monkeypatch.setattr(P, "_check", counting)
    path = save_dataset(make(), tmp_path / "d.h5")
    first = load_dataset(path)
    load_dataset(path)
    (tmp_path / "copy.h5").write_bytes(path.read_bytes())
    load_dataset(tmp_path / "copy.h5")  # the same bytes: known good
    assert calls == [str(path)]
    changed = first.replace(commands=first.commands + 1)
    save_dataset(changed, path)  # new bytes under the old name: checked again
    load_dataset(path)
    assert calls == [str(path), str(path)]


def test_one_child_serves_many_files_and_a_lost_one_is_replaced(tmp_path, monkeypatch):
    monkeypatch.delenv(P.ENV_SWITCH, raising=False)
    paths = [save_dataset(make().replace(step=np.full(4, k)), tmp_path / f"{k}.h5") for k in (1, 2)]
    P.preflight(paths[0])
    child = P._WORKER.proc
    P.preflight(paths[1])
    assert P._WORKER.proc is child and child.poll() is None  # reused, waiting for the next
    child.kill()  # lost between two files (the OOM killer, a stray kill): not a file's fault
    child.wait()
    P._MEMO.clear()
    P.preflight(paths[0])  # noticed and replaced: the file passes
    assert P._WORKER.proc is not child and P._WORKER.proc.poll() is None
    monkeypatch.setenv(P.ENV_TIMEOUT, "0.5")  # the child is warm: 0.5 s is plenty for a file
    with pytest.raises(DatasetError, match="did not finish within 0.5 s"):
        P.preflight(HANGS[0])
    assert P._WORKER is None  # the hung child was killed ...
    P._MEMO.clear()
    monkeypatch.delenv(P.ENV_TIMEOUT)
    P.preflight(paths[1])  # ... and the next file gets a fresh one
    assert P._WORKER.proc.poll() is None


def test_the_check_can_be_switched_off_and_its_limit_is_validated(tmp_path, monkeypatch):
    path = save_dataset(make(), tmp_path / "d.h5")
    monkeypatch.setattr(P, "_CHILD", "import time; time.sleep(600)")
    monkeypatch.setenv(P.ENV_SWITCH, "0")
    assert isinstance(load_dataset(path), Dataset)  # no child at all
    monkeypatch.delenv(P.ENV_SWITCH)
    for bad in ("0", "-1", "nan", "soon", "1e9"):
        monkeypatch.setenv(P.ENV_TIMEOUT, bad)
        with pytest.raises(ConfigError, match=P.ENV_TIMEOUT):
            load_dataset(path)


def test_the_child_reads_every_attribute_and_chunk_index_but_no_data(tmp_path, monkeypatch):
    with_rgb = make().replace(rgb=np.zeros((6, 8, 8, 3), dtype=np.uint8))
    path = save_dataset(with_rgb, tmp_path / "r.h5")
    read_attrs, read_data, chunk_walks = set(), [], []
    real_get = h5py.AttributeManager.__getitem__
    real_read = h5py.Dataset.__getitem__
    real_walk = P._walk_chunks

    def get(self, name):
        read_attrs.add((h5py.h5i.get_name(self._id).decode(), name))
        return real_get(self, name)

    def read(self, *args, **kwargs):
        read_data.append(self.name)
        return real_read(self, *args, **kwargs)

    def walk(dset):
        chunk_walks.append(dset.name)
        return real_walk(dset)

    monkeypatch.setattr(h5py.AttributeManager, "__getitem__", get)
    monkeypatch.setattr(h5py.Dataset, "__getitem__", read)
    monkeypatch.setattr(P, "_walk_chunks", walk)
    P.check_file(str(path))
    with h5py.File(path, "r") as f:
        expected = {("/", name) for name in f.attrs}
        f.visititems(lambda n, o: expected.update((o.name, a) for a in o.attrs))
        chunked = sorted(o.name for o in _objects(f) if o.chunks is not None)
    assert expected <= read_attrs, sorted(expected - read_attrs)
    assert ("/frames", "DIMENSION_LIST") in read_attrs and ("/", "content_hash") in read_attrs
    assert read_data == []
    assert chunked and sorted(chunk_walks) == chunked


def _objects(f):
    found = []
    f.visititems(lambda n, o: found.append(o) if isinstance(o, h5py.Dataset) else None)
    return found


def test_the_child_survives_links_cycles_and_missing_files(tmp_path):
    path = save_dataset(make(), tmp_path / "d.h5")
    with h5py.File(path, "a") as f:
        f["patterns/up"] = f["/"]  # a hard-link cycle
        f["soft"] = h5py.SoftLink("/nowhere")
        f["ext"] = h5py.ExternalLink("/nonexistent.h5", "/x")
    assert P.main([str(path)]) == 0
    assert P.main([str(tmp_path / "missing.h5")]) == 0  # the loader reports it
    (tmp_path / "junk.h5").write_bytes(b"not hdf5")
    assert P.main([str(tmp_path / "junk.h5")]) == 0
    assert P.main([]) == 2


def test_the_child_runs_as_the_loader_starts_it(tmp_path, monkeypatch):
    """The real child (no monkeypatching) passes a valid file and does not hang on a signal."""
    monkeypatch.delenv(P.ENV_SWITCH, raising=False)
    path = save_dataset(make(), tmp_path / "d.h5")
    start = time.monotonic()
    P.preflight(path)
    assert time.monotonic() - start < 60
