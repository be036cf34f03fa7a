"""Disk full on a real small file system: ``collect`` and training leave nothing partial.

A 16 MiB tmpfs is mounted in a private mount namespace (``unshare``; as root, or as a user
where unprivileged user namespaces are allowed) and filled with a filler file until only a
little space is left. Then a tiny P1 collection and a tiny forward-model training run there:
each must fail (ENOSPC) without leaving a file under its final name or a temporary behind,
and once the filler is removed, a rerun must give byte-identical output to an uninterrupted
run on an ordinary disk (the collection resumes from ``OUT.partial/``, the training from its
checkpoint). Where no tmpfs can be mounted the test is skipped with the reason.

``reproduce`` runs there too, through the command line, with one cheap experiment
(``--only p2.fig4`` at tiny scale: a 45 kB dataset, a figure, the results and the report; about
10 s a run) and 20 kB left: it must exit with status 2 and one line saying the disk is full
(no traceback), leave no ``results.json``, no report and no temporary behind, and a rerun with
space must give the ``results.json`` of an uninterrupted run (timings aside). The order of
``results.json`` and the report when the report's write fails is tested with an injected ENOSPC
in ``tests/experiments/test_cache_hygiene.py``.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest

_SMALL_DISK = r"""
import json, os, sys
from pathlib import Path

mnt, ref = Path(sys.argv[1]), Path(sys.argv[2])


def fill(leave):
    st = os.statvfs(mnt)
    free = st.f_bavail * st.f_frsize
    with open(mnt / "filler", "wb") as fh:
        fh.write(b"\0" * max(0, free - leave))


def unfill():
    (mnt / "filler").unlink()


def listing():
    return sorted(str(p.relative_to(mnt)) for p in mnt.rglob("*") if p.name != "filler")
"""
"""What both child scripts start with: the small disk ``mnt``, the ordinary one ``ref``, the
filler that leaves ``leave`` bytes free, and a listing of what is on the small disk."""

SCRIPT = (
    _SMALL_DISK
    + r"""
import errno
from anticipation.explore.dataset import load_dataset
from anticipation.explore.protocols import collect
from anticipation.models.io import load_model_dir
from anticipation.models.pixel_mlp import PixelForwardModel
from anticipation.models.training import CHECKPOINT_KIND

out = {}


def failure(exc):
    return {"type": type(exc).__name__, "enospc": getattr(exc, "errno", None) == errno.ENOSPC
            or "No space left" in str(exc)}


def run_collect(path):
    return collect("p1", "tiny", seed=0, out_path=path, progress=False, patterns=24)


def model():
    return PixelForwardModel(radius=2, n_hidden=4, epochs=6, progress=False, seed=5)


def train(data, where):
    m = model().fit(data, checkpoint_dir=where / "ckpt", checkpoint_every=2)
    m.save(where / "model")


def size(path):
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


# uninterrupted runs on an ordinary disk
run_collect(ref / "p1.h5")
train(load_dataset(ref / "p1.h5", kind="retina"), ref)
ckpt_size = size(ref / "ckpt")

# collect with 50 kB left (the dataset needs about 150 kB)
fill(50_000)
try:
    run_collect(mnt / "p1.h5")
    out["collect_error"] = None
except Exception as exc:
    out["collect_error"] = failure(exc)
out["after_collect"] = listing()
unfill()
run_collect(mnt / "p1.h5")
out["collect_identical"] = (mnt / "p1.h5").read_bytes() == (ref / "p1.h5").read_bytes()

# train with room for one checkpoint but not for its replacement
data = load_dataset(mnt / "p1.h5", kind="retina")
fill(int(1.5 * ckpt_size))
try:
    train(data, mnt)
    out["train_error"] = None
except Exception as exc:
    out["train_error"] = failure(exc)
out["after_train"] = listing()
out["checkpoint_epoch"] = (
    load_model_dir(mnt / "ckpt", CHECKPOINT_KIND)[1]["extra"]["epoch"]
    if (mnt / "ckpt").exists() else None
)
unfill()
train(data, mnt)
out["weights_identical"] = (
    (mnt / "model" / "weights.safetensors").read_bytes()
    == (ref / "model" / "weights.safetensors").read_bytes()
)
out["final"] = listing()
print(json.dumps(out))
"""
)

REPRODUCE = (
    _SMALL_DISK
    + r"""
import subprocess


def reproduce(out):
    command = [sys.executable, "-m", "anticipation", "reproduce", "--scale", "tiny", "--only",
               "p2.fig4", "--out", str(out), "--workers", "1", "--quiet"]
    proc = subprocess.run(command, capture_output=True, text=True, timeout=600)
    return {"status": proc.returncode, "stderr": proc.stderr[-3000:]}


out = {"reference": reproduce(ref / "run")}
fill(20_000)  # the run's dataset alone needs about 45 kB
out["full"] = reproduce(mnt / "run")
out["after_full"] = listing()
unfill()
out["rerun"] = reproduce(mnt / "run")
out["final"] = listing()
out["results"] = [
    json.loads((where / "run" / "results.json").read_text()) for where in (ref, mnt)
]
print(json.dumps(out))
"""
)

_MOUNT = 'mount -t tmpfs -o size={size} tmpfs "$1" && shift && exec "$@"'
_NO_TIMINGS = {"seconds", "computed_seconds", "started_utc", "machine", "cached"}
"""Keys of results.json that differ between two runs of the same experiments (timings, the
machine, and whether a stage was already cached)."""


def _without_timings(value):
    if isinstance(value, dict):
        return {k: _without_timings(v) for k, v in value.items() if k not in _NO_TIMINGS}
    if isinstance(value, list):
        return [_without_timings(v) for v in value]
    return value


def _namespace_prefix(probe_dir) -> list[str] | None:
    """An ``unshare`` command line under which a tmpfs can be mounted, or ``None``."""
    if shutil.which("unshare") is None:
        return None
    candidates = [["unshare", "--mount"], ["unshare", "--user", "--map-root-user", "--mount"]]
    if os.geteuid() != 0:
        candidates = candidates[1:]
    for prefix in candidates:
        try:
            proc = subprocess.run(
                [*prefix, "sh", "-c", _MOUNT.format(size="1m"), "sh", str(probe_dir), "true"],
                capture_output=True,
                timeout=30,
            )
        except (OSError, subprocess.TimeoutExpired):
            continue
        if proc.returncode == 0:
            return prefix
    return None


def _on_a_small_disk(tmp_path, script: str) -> list[str]:
    """The command that runs ``script MNT REF`` with a 16 MiB tmpfs mounted at MNT (or skips)."""
    mnt, ref = tmp_path / "small", tmp_path / "ref"
    mnt.mkdir()
    ref.mkdir()
    prefix = _namespace_prefix(mnt)
    if prefix is None:
        pytest.skip(
            "no small file system can be mounted here: needs `unshare` and a tmpfs mount in a "
            "private mount namespace (root, or unprivileged user namespaces enabled)"
        )
    command = [*prefix, "sh", "-c", _MOUNT.format(size="16m"), "sh", str(mnt)]
    return [*command, sys.executable, "-c", script, str(mnt), str(ref)]


def test_full_disk_leaves_nothing_partial_and_a_rerun_equals_an_uninterrupted_run(tmp_path):
    command = _on_a_small_disk(tmp_path, SCRIPT)
    proc = subprocess.run(
        command,
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])

    assert out["collect_error"] is not None and out["collect_error"]["enospc"], out
    assert "p1.h5" not in out["after_collect"]  # no partial dataset under the final name
    assert not [p for p in out["after_collect"] if p.endswith(".tmp")], out["after_collect"]
    assert out["collect_identical"]  # resumed from p1.h5.partial/, byte-identical

    assert out["train_error"] is not None and out["train_error"]["enospc"], out
    assert "model" not in out["after_train"]
    assert not [p for p in out["after_train"] if p.endswith(".tmp")], out["after_train"]
    assert out["checkpoint_epoch"] == 2  # the last checkpoint that fitted is intact
    assert out["weights_identical"]  # resumed from it, bit-identical to an uninterrupted run
    assert not [p for p in out["final"] if p.endswith((".tmp", ".lock", ".old"))]


def test_reproduce_on_a_full_disk_fails_cleanly_and_a_rerun_equals_an_uninterrupted_run(tmp_path):
    command = _on_a_small_disk(tmp_path, REPRODUCE)
    env = {**os.environ, "OMP_NUM_THREADS": "1", "ANTICIPATION_FSYNC": "0"}
    proc = subprocess.run(command, capture_output=True, text=True, timeout=900, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])

    assert out["reference"]["status"] == 0, out["reference"]["stderr"]
    full = out["full"]
    assert full["status"] == 2, full["stderr"]
    lines = full["stderr"].strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("anticipation: error: "), full["stderr"]
    assert "no space left on the device; free space and rerun" in lines[0]
    assert "Traceback" not in full["stderr"]
    left = out["after_full"]
    for name in ("run/results.json", "run/report.html", "run/report.md"):
        assert name not in left, left  # nothing describes a run that did not happen
    assert not [p for p in left if p.endswith((".tmp", ".lock", ".old"))], left

    assert out["rerun"]["status"] == 0, out["rerun"]["stderr"]
    assert {"run/results.json", "run/report.html", "run/report.md"} <= set(out["final"])
    assert not [p for p in out["final"] if p.endswith((".tmp", ".lock", ".old"))]
    reference, rerun = (_without_timings(doc) for doc in out["results"])
    assert reference["experiments"]["p2.fig4"]["status"] == "ok"
    assert rerun == reference
