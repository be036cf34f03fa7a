"""The stage cache of ``reproduce``: location-free keys, self-healing, concurrency, output order.

Each test reproduces a failure of issue 20: P1 keys that changed with the spelling of ``--out``
(a relative and an absolute path retrained the forward model), a damaged cached artifact that
made every run fail until deleted by hand, concurrent builders of one artifact, and a report
written before ``results.json`` (a full disk left a report describing a missing results file).
"""

from __future__ import annotations

import errno
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from anticipation.experiments import base
from anticipation.experiments.base import (
    CacheWarning,
    Experiment,
    ExperimentResult,
    RunContext,
    _relative_paths,
)
from anticipation.experiments.driver import reproduce as rep
from anticipation.experiments.p1 import _pipeline as p1
from anticipation.models.io import WEIGHTS, load_model_dir, save_model_dir

# --------------------------------------------------------------------------- keys


class _KeyRecorder(RunContext):
    """A context that records every stage's key and builds only the (fake) dataset."""

    def __post_init__(self) -> None:
        super().__post_init__()
        self.keys: dict[str, str] = {}

    def artifact(self, stage, params, build):
        self.keys[stage] = self.artifact_key(stage, params)
        if stage == "p1-dataset":
            return super().artifact(stage, params, lambda tmp: (tmp / "p1.h5").write_bytes(b"h"))
        return self.cache_dir / f"{stage}-{self.keys[stage]}"  # not built: only keys matter


def _p1_keys(out: str | Path) -> dict[str, str]:
    ctx = _KeyRecorder(out_dir=out, scale="tiny")
    p1.p1_forward(ctx, 0)
    p1.p1_forward(ctx, 0, model="transport")
    p1.p1_denoiser(ctx, 0, q=5)
    return ctx.keys


def test_p1_keys_do_not_depend_on_how_out_is_spelled(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "link").symlink_to(tmp_path, target_is_directory=True)
    reference = _p1_keys(tmp_path / "run")
    assert set(reference) == {
        "p1-dataset",
        "p1-forward",
        "p1-forward-transport",
        "p1-neural-gas",
        "p1-denoiser",
    }
    for spelling in ("run", "./run", "run/", str(tmp_path / "link" / "run"), "link/../run"):
        assert _p1_keys(spelling) == reference, spelling


def test_relative_path_strings_enter_keys_by_their_place_in_the_cache(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cache = tmp_path / "out" / "cache"
    (cache / "stage-1").mkdir(parents=True)
    (tmp_path / "p1").mkdir()  # a relative string naming something outside the cache
    values = {"a": "out/cache/stage-1", "b": str(cache / "stage-1"), "c": "p1", "d": "tiny"}
    assert _relative_paths(values, Path("out/cache")) == {
        "a": "cache:stage-1",
        "b": "cache:stage-1",
        "c": "p1",
        "d": "tiny",
    }


# --------------------------------------------------------------------------- damaged artifacts


def _counting_build(calls: list[int]):
    def build(tmp: Path) -> None:
        calls.append(1)
        save_model_dir(tmp / "model", "toy", {"w": torch.arange(4.0)}, {"lr": 0.1})
        (tmp / "notes.txt").write_text("made by the toy stage")

    return build


def _flip_byte(path: Path, offset: int = -3) -> None:
    data = bytearray(path.read_bytes())
    data[offset] ^= 0xFF
    path.write_bytes(bytes(data))


@pytest.mark.parametrize(
    "damage",
    [
        pytest.param(lambda a: _flip_byte(a / "model" / WEIGHTS), id="flipped-byte"),
        pytest.param(lambda a: (a / "notes.txt").write_text("made"), id="truncated"),
        pytest.param(lambda a: (a / "model" / WEIGHTS).unlink(), id="deleted-file"),
        pytest.param(lambda a: (a / ".complete").write_text("{not json"), id="bad-marker"),
        pytest.param(lambda a: (a / ".complete").unlink(), id="no-marker"),
    ],
)
def test_a_damaged_artifact_is_rebuilt_with_a_warning(tmp_path, damage):
    ctx = RunContext(out_dir=tmp_path, scale="tiny")
    calls: list[int] = []
    art = ctx.artifact("toy.model", {"n": 1}, _counting_build(calls))
    assert ctx.artifact("toy.model", {"n": 1}, _counting_build(calls)) == art and calls == [1]
    damage(art)
    assert not ctx.is_cached("toy.model", {"n": 1})
    with pytest.warns(CacheWarning, match="removing it and building it again"):
        assert ctx.artifact("toy.model", {"n": 1}, _counting_build(calls)) == art
    assert calls == [1, 1]
    tensors, _ = load_model_dir(art / "model", "toy")  # a valid model again, no hand deletion
    assert torch.equal(tensors["w"], torch.arange(4.0))
    assert ctx.is_cached("toy.model", {"n": 1})


def test_markers_of_earlier_versions_are_trusted(tmp_path):
    ctx = RunContext(out_dir=tmp_path, scale="tiny")
    calls: list[int] = []
    art = ctx.artifact("toy.model", {"n": 1}, _counting_build(calls))
    record = json.loads((art / ".complete").read_text())
    (art / ".complete").write_text(json.dumps({"stage": record["stage"], "params": {}}))
    assert ctx.artifact("toy.model", {"n": 1}, _counting_build(calls)) == art and calls == [1]


# --------------------------------------------------------------------------- concurrency

_BUILDER = """
import os, sys
from pathlib import Path
from anticipation.experiments.base import RunContext

out, who = Path(sys.argv[1]), sys.argv[2]
ctx = RunContext(out_dir=out, scale="tiny")
failures = 0

def build(tmp, i):
    with open(out / "builds.log", "a") as log:
        log.write(f"{i}\\n")
    for k in range(3):
        (tmp / f"part{k}").write_text(f"{i}:{k}")

for i in range(20):
    try:
        art = ctx.artifact("shared", {"i": i}, lambda tmp: build(tmp, i))
        assert [(art / f"part{k}").read_text() for k in range(3)] == [f"{i}:{k}" for k in range(3)]
    except Exception as exc:
        failures += 1
        print(repr(exc), file=sys.stderr)
print(failures)
"""


def test_processes_building_the_same_artifacts_take_turns(tmp_path):
    # 8 processes x the same 20 artifacts: no failure, and each artifact is built exactly once
    # (the others wait for the lock and reuse it) instead of 8 racing copies.
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _BUILDER, str(tmp_path), str(k)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env={**os.environ, "OMP_NUM_THREADS": "1"},
        )
        for k in range(8)
    ]
    outputs = [p.communicate(timeout=120) for p in procs]
    assert [out.strip() for out, _ in outputs] == ["0"] * 8, [err for _, err in outputs]
    assert sorted(int(x) for x in (tmp_path / "builds.log").read_text().split()) == list(range(20))
    leftovers = [p.name for p in (tmp_path / "cache").iterdir() if p.name.startswith(".")]
    assert leftovers == []  # no temporaries, no lock files


# --------------------------------------------------------------------------- output order


@pytest.fixture
def counter_registry(monkeypatch):
    """One toy experiment whose measured value counts the runs (so each run's results differ)."""
    monkeypatch.setattr(base, "_REGISTRY", {})
    monkeypatch.setattr(rep, "experiment_modules", lambda: [])
    runs: list[int] = []

    def run(ctx):
        runs.append(1)
        return ExperimentResult("p1.count", "Count", values={"run": len(runs)})

    return {"p1.count": Experiment("p1.count", "p1", "Count", run)}


def _reproduce(out: Path, experiments):
    return rep.reproduce(
        out, scale="tiny", workers=1, progress=False, rerun=True, experiments=experiments
    )


def _full_disk_for(name: str, monkeypatch) -> None:
    """ENOSPC when the atomic writer of ``name`` writes its temporary file."""
    real = Path.write_text

    def write_text(self, *args, **kwargs):
        if self.name.startswith(f".{name}."):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self))
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Path, "write_text", write_text)


def _run_value(out: Path) -> int:
    return json.loads((out / "results.json").read_text())["experiments"]["p1.count"]["values"][
        "run"
    ]


def test_a_full_disk_while_writing_the_report_leaves_no_stale_report(
    tmp_path, counter_registry, monkeypatch
):
    # report.md is written after report.html: the new html is removed with the stale md
    _reproduce(tmp_path, counter_registry)
    assert (tmp_path / "report.html").is_file() and _run_value(tmp_path) == 1
    with monkeypatch.context() as m:
        _full_disk_for("report.md", m)
        with pytest.raises(OSError, match="No space"):
            _reproduce(tmp_path, counter_registry)
    assert _run_value(tmp_path) == 2  # results.json was written first
    assert not (tmp_path / "report.html").exists() and not (tmp_path / "report.md").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")] == []
    _reproduce(tmp_path, counter_registry)  # with space again: all three agree
    assert _run_value(tmp_path) == 3 and "p1.count" in (tmp_path / "report.md").read_text()


def test_a_full_disk_while_writing_results_keeps_the_previous_run_consistent(
    tmp_path, counter_registry, monkeypatch
):
    _reproduce(tmp_path, counter_registry)
    before = {n: (tmp_path / n).read_bytes() for n in ("results.json", "report.html", "report.md")}
    with monkeypatch.context() as m:
        _full_disk_for("results.json", m)
        with pytest.raises(OSError, match="No space"):
            _reproduce(tmp_path, counter_registry)
    after = {n: (tmp_path / n).read_bytes() for n in before}
    assert after == before  # the report was not rewritten to describe unwritten results
