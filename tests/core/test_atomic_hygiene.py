"""Crash hygiene of the atomic writers: permissions, fsync, stale temporaries, locks, signals.

Each test reproduces a failure of issue 20 ("cache and crash hygiene", "disk full"): files of a
model directory written 0600, writers that never fsync, temporaries left by a SIGKILL that are
never removed, concurrent ``atomic_dir`` writers failing with "Directory not empty", a full
disk leaving a partial file, and a trainer without a SIGTERM handler.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from _p1_synthetic import make_dataset
from anticipation import _atomic
from anticipation._atomic import (
    atomic_dir,
    atomic_path,
    file_lock,
    remove_stale_temporaries,
    sigterm_as_interrupt,
    write_text_atomic,
)
from anticipation.models.io import MANIFEST, WEIGHTS, load_model_dir, save_model_dir
from anticipation.models.pixel_mlp import PixelForwardModel
from anticipation.models.training import CHECKPOINT_KIND


@pytest.fixture
def umask022():
    previous = os.umask(0o022)
    try:
        yield
    finally:
        os.umask(previous)


def _mode(path: Path) -> int:
    return path.stat().st_mode & 0o777


def _temporaries(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir() if p.name.endswith(".tmp"))


# --------------------------------------------------------------------------- permissions


def test_every_file_of_a_model_directory_gets_the_umask_permissions(tmp_path, umask022):
    model = save_model_dir(tmp_path / "model", "toy", {"w": torch.ones(3)}, {"a": 1})
    assert _mode(model / WEIGHTS) == 0o644  # was 0600 (safetensors), manifest 0644
    assert _mode(model / MANIFEST) == 0o644
    assert _mode(model) == 0o755


def test_atomic_dir_and_atomic_path_follow_the_umask(tmp_path, umask022):
    with atomic_dir(tmp_path / "art") as tmp:
        fd, private = tempfile.mkstemp(dir=tmp)  # 0600, like many writers make them
        os.close(fd)
        (tmp / "sub").mkdir(mode=0o700)
        (tmp / "sub" / "x.txt").write_text("x")
        os.chmod(tmp / "sub" / "x.txt", 0o600)
        (tmp / "run.sh").write_text("#!/bin/sh\n")
        os.chmod(tmp / "run.sh", 0o700)
    art = tmp_path / "art"
    assert _mode(art / Path(private).name) == 0o644
    assert _mode(art / "sub") == 0o755 and _mode(art / "sub" / "x.txt") == 0o644
    assert _mode(art / "run.sh") == 0o755  # an executable stays executable
    assert _mode(write_text_atomic(tmp_path / "a.json", "{}")) == 0o644
    os.umask(0o077)
    assert _mode(write_text_atomic(tmp_path / "b.json", "{}")) == 0o600  # a stricter umask holds


# --------------------------------------------------------------------------- fsync


def test_writers_fsync_the_data_before_and_the_directory_after_the_rename(tmp_path, monkeypatch):
    synced: list[str] = []
    real_fsync = os.fsync

    def spy(fd):
        synced.append(os.readlink(f"/proc/self/fd/{fd}"))
        return real_fsync(fd)

    monkeypatch.setattr(os, "fsync", spy)
    monkeypatch.delenv("ANTICIPATION_FSYNC", raising=False)  # the default: durable
    write_text_atomic(tmp_path / "r.json", "{}")
    assert Path(synced[0]).name.startswith(".r.json.p") and synced[-1] == str(tmp_path)
    synced.clear()
    with atomic_dir(tmp_path / "m") as tmp:
        (tmp / "a").write_text("a")
        (tmp / "b").mkdir()
        (tmp / "b" / "c").write_text("c")
    names = [Path(s).name for s in synced]
    assert {"a", "c"} <= set(names)  # every file
    assert str(tmp_path) == synced[-1]  # the parent, after the rename


# --------------------------------------------------------------------------- stale temporaries


def _killed_writer(final: Path, kind: str) -> None:
    """A process that starts writing ``final`` and is killed with SIGKILL mid-write."""
    code = (
        "import os, signal, sys\n"
        "from anticipation._atomic import atomic_dir, atomic_path\n"
        f"cm = ({kind})(sys.argv[1])\n"
        "tmp = cm.__enter__()\n"
        "(tmp / 'half' if tmp.is_dir() else tmp).write_text('half')\n"
        "os.kill(os.getpid(), signal.SIGKILL)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code, str(final)], capture_output=True)
    assert proc.returncode == -signal.SIGKILL, proc.stderr


def test_temporaries_of_killed_writers_are_removed_by_the_next_writer(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    _killed_writer(tmp_path / "a" / "model", "atomic_dir")
    _killed_writer(tmp_path / "b" / "data.h5", "lambda p: atomic_path(p, suffix='.h5')")
    assert len(_temporaries(tmp_path / "a")) == len(_temporaries(tmp_path / "b")) == 1
    save_model_dir(tmp_path / "a" / "model", "toy", {"w": torch.ones(2)}, {})
    assert _temporaries(tmp_path / "a") == []
    with atomic_path(tmp_path / "b" / "data.h5", suffix=".h5") as tmp:
        tmp.write_text("full")
    assert _temporaries(tmp_path / "b") == []


def test_stale_rule_keeps_live_writers_and_goes_by_age_otherwise(tmp_path):
    final = tmp_path / "x.npz"
    day = time.time() - 2 * _atomic.STALE_SECONDS
    tag = _atomic._namespace_tag()
    live = tmp_path / f".x.npz.p{os.getppid()}-{tag}.abcdefgh.tmp"  # our parent is alive
    other_host_new = tmp_path / ".x.npz.p1-00000000.abcdefgh.tmp"
    other_host_old = tmp_path / ".x.npz.p2-00000000.abcdefgh.tmp"
    legacy_new = tmp_path / ".x.npz.k3j4h5g6.tmp"
    legacy_old = tmp_path / ".x.npz.a1b2c3d4.npz.tmp"
    old_swap = tmp_path / ".x.npz.old"
    unrelated = tmp_path / ".y.npz.a1b2c3d4.tmp"
    for path in (live, other_host_new, other_host_old, legacy_new, legacy_old, unrelated):
        path.write_text("t")
    old_swap.mkdir()
    for path in (other_host_old, legacy_old, old_swap, unrelated):
        os.utime(path, (day, day))
    assert remove_stale_temporaries(final) == 3
    left = {p.name for p in tmp_path.iterdir()}
    assert left == {live.name, other_host_new.name, legacy_new.name, unrelated.name}


def _dead_pid() -> int:
    proc = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True
    )
    return int(proc.stdout)  # that process has exited (and was reaped by run)


def test_any_write_into_a_directory_sweeps_the_dead_writers_temporaries_of_other_names(tmp_path):
    # a cache stage killed mid-write whose key then changed: its name is never written again
    _killed_writer(tmp_path / "stage-0123abcd", "atomic_dir")
    assert [n for n in _temporaries(tmp_path) if n.startswith(".stage-0123abcd.")]  # left behind
    _killed_writer(tmp_path / "old-data.h5", "lambda p: atomic_path(p, suffix='.h5')")
    # that writer's start swept the dead stage's temporary; its own is left in turn
    assert [n.split(".p")[0] for n in _temporaries(tmp_path)] == [".old-data.h5"]
    tag, day = _atomic._namespace_tag(), time.time() - 2 * _atomic.STALE_SECONDS
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        keep = {
            # live writers of other names: this process, another live process
            f".mine.json.p{os.getpid()}-{tag}.abcdefgh.tmp",
            f".other.json.p{sleeper.pid}-{tag}.abcdefgh.tmp",
            # another machine / PID namespace: only by age, and this one is young
            ".shared.json.p7-00000000.abcdefgh.tmp",
            # names this module does not certainly own are never swept for other outputs
            ".notes.k3j4h5g6.tmp",
            ".report.html.old",
            "user.tmp",
        }
        gone = {
            f".dead.json.p{_dead_pid()}-{tag}.abcdefgh.tmp",  # same machine, owner gone
            ".ancient.json.p7-00000000.abcdefgh.tmp",  # another namespace, untouched 2 days
        }
        for name in keep | gone:
            (tmp_path / name).write_text("t")
        for name in (".ancient.json.p7-00000000.abcdefgh.tmp", ".notes.k3j4h5g6.tmp"):
            os.utime(tmp_path / name, (day, day))
        write_text_atomic(tmp_path / "results.json", "{}\n")  # any write into the directory
        left = {p.name for p in tmp_path.iterdir()}
        assert left == keep | {"results.json"}
    finally:
        sleeper.kill()
        sleeper.wait()


# --------------------------------------------------------------------------- locks, races

_RACER = """
import sys
from pathlib import Path
from anticipation._atomic import atomic_dir

final, who, mode = Path(sys.argv[1]), sys.argv[2], sys.argv[3]
failures = 0
for i in range(20):
    try:
        with atomic_dir(final, exist_ok_if_complete=(mode == "keep")) as tmp:
            (tmp / "a").write_text(who)
            (tmp / "b").write_text(who)
    except OSError as exc:
        failures += 1
        print(exc, file=sys.stderr)
print(failures)
"""


def test_concurrent_writers_of_one_directory_never_fail(tmp_path):
    # 8 processes x 20 writes of one directory; before the lock about 1 in 6 failed with
    # "Directory not empty". Half replace what they find, half keep a complete one (a cache).
    final = tmp_path / "artifact"
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _RACER, str(final), str(k), ("replace", "keep")[k % 2]],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for k in range(8)
    ]
    outputs = [p.communicate(timeout=120) for p in procs]
    assert [int(out.strip()) for out, _ in outputs] == [0] * 8, [err for _, err in outputs]
    a, b = (final / "a").read_text(), (final / "b").read_text()
    assert a == b  # one writer's complete directory, never a mix
    assert sorted(p.name for p in tmp_path.iterdir()) == ["artifact"]  # no temporaries or locks


def test_file_lock_is_reentrant_and_removes_its_file(tmp_path):
    final = tmp_path / "art"
    with file_lock(final) as lock:
        assert lock.name == ".art.lock" and lock.exists()
        with file_lock(final), atomic_dir(final) as tmp:  # commits under the same lock
            (tmp / "x").write_text("x")
        assert lock.exists()
    assert not lock.exists() and (final / "x").read_text() == "x"


# --------------------------------------------------------------------------- disk full


def _enospc(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_full_disk_while_writing_leaves_the_final_name_untouched(tmp_path, monkeypatch):
    write_text_atomic(tmp_path / "r.json", "old")
    save_model_dir(tmp_path / "m", "toy", {"w": torch.zeros(2)}, {})
    with pytest.raises(OSError, match="No space"), atomic_path(tmp_path / "r.json") as tmp:
        tmp.write_text("ne")
        _enospc()
    with pytest.raises(OSError, match="No space"), atomic_dir(tmp_path / "m") as tmp:
        (tmp / WEIGHTS).write_text("partial")
        _enospc()
    monkeypatch.setattr(os, "fsync", _enospc)  # the data hits the disk only at fsync
    monkeypatch.delenv("ANTICIPATION_FSYNC", raising=False)
    with pytest.raises(OSError, match="No space"):
        write_text_atomic(tmp_path / "r.json", "new")
    with pytest.raises(OSError, match="No space"):
        save_model_dir(tmp_path / "m", "toy", {"w": torch.ones(2)}, {})
    monkeypatch.undo()
    assert (tmp_path / "r.json").read_text() == "old"
    assert torch.equal(load_model_dir(tmp_path / "m", "toy")[0]["w"], torch.zeros(2))
    assert _temporaries(tmp_path) == []


# --------------------------------------------------------------------------- signals


def test_sigterm_as_interrupt_raises_keyboard_interrupt_and_restores_the_handler():
    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(KeyboardInterrupt, match="signal 15"), sigterm_as_interrupt():
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(1)  # the handler runs between bytecodes; never reached
    assert signal.getsignal(signal.SIGTERM) is before
    previous = signal.signal(signal.SIGTERM, signal.SIG_IGN)
    try:
        with sigterm_as_interrupt():  # an ignored SIGTERM (nohup) stays ignored
            os.kill(os.getpid(), signal.SIGTERM)
    finally:
        signal.signal(signal.SIGTERM, previous)


@pytest.fixture(scope="module")
def data():
    return make_dataset(np.random.default_rng(3), n_sequences=10, steps=3)


def _small(**kw):
    return PixelForwardModel(radius=2, n_hidden=4, progress=False, seed=11, **kw)


@pytest.fixture
def default_signal_handlers():
    """Python's own handlers for SIGINT and SIGTERM during the test, whatever the launcher set.

    A shell starts background jobs with SIGINT ignored, and an ignored signal must stay ignored
    (``nohup`` semantics), so without this the SIGINT case would test the launcher, not the code.
    """
    before = {s: signal.getsignal(s) for s in (signal.SIGTERM, signal.SIGINT)}
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    yield
    for s, handler in before.items():
        signal.signal(s, handler)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_signal_during_training_checkpoints_the_epoch_and_resumes_bit_identically(
    data, tmp_path, signum, default_signal_handlers
):
    full = _small(epochs=7).fit(data)
    ckpt = tmp_path / "ckpt"

    def send(epoch, history):
        if epoch == 3:  # not a checkpoint epoch (every 4)
            os.kill(os.getpid(), signum)

    before = {s: signal.getsignal(s) for s in (signal.SIGTERM, signal.SIGINT)}
    with pytest.raises(KeyboardInterrupt, match="after epoch 3"):
        _small(epochs=7).fit(data, checkpoint_dir=ckpt, checkpoint_every=4, callback=send)
    assert {s: signal.getsignal(s) for s in before} == before
    _, manifest = load_model_dir(ckpt, CHECKPOINT_KIND)
    assert manifest["extra"]["epoch"] == 3  # no finished epoch lost
    resumed = _small(epochs=7).fit(data, checkpoint_dir=ckpt, checkpoint_every=4)
    for a, b in zip(full._params(), resumed._params(), strict=True):
        assert torch.equal(a, b)
    assert resumed.history_.train_loss == full.history_.train_loss
    assert json.loads((ckpt / MANIFEST).read_text())["extra"]["epoch"] == 7


def test_sigterm_without_checkpoint_stops_training_at_once(data, default_signal_handlers):
    def send(epoch, history):
        if epoch == 2:
            os.kill(os.getpid(), signal.SIGTERM)

    epochs_run = []
    with pytest.raises(KeyboardInterrupt):
        _small(epochs=50).fit(data, callback=lambda e, h: (epochs_run.append(e), send(e, h)))
    assert epochs_run[-1] <= 3
