"""The benchmark scripts still run against the library (at small sizes; nothing is timed here).

A benchmark that no test runs goes stale silently: ``bench_collect.py`` once gave the P2
protocols P1's camera after P2 got its own, and the robot could not move in the circle. These
smoke tests run each script in a subprocess at a small size and check that it prints its report;
the speed targets themselves are read off the benchmarks' output, never asserted in tests.
"""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"


def _run(script: str, *args: str) -> str:
    res = subprocess.run(
        [sys.executable, str(BENCH / script), *args],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    return res.stdout


def test_bench_collect_runs_every_protocol_with_its_camera():
    out = _run("bench_collect.py", "--patterns", "70")
    rows = {line.split()[0]: line for line in out.splitlines()[1:] if line.strip()}
    assert set(rows) == {"p1", "p2-train", "p2-test"}, out
    # P2's robot, with its own camera, stops before touching a brick (its too-close
    # thresholds); given P1's camera it touched bricks 11 and 19 times at this size
    for name in ("p2-train", "p2-test"):
        assert rows[name].rstrip().endswith("contacts 0)"), rows[name]


def test_bench_training_reports_the_ratio():
    out = _run("bench_training.py", "--patterns", "64", "--autograd-patterns", "16")
    assert "compute bound" in out and "ratio" in out, out


@pytest.mark.parametrize("script", ["bench_render.py", "bench_anticipation.py", "bench_drive.py"])
def test_fixed_size_benchmarks_run(script):
    args = ("--frames", "2") if script == "bench_render.py" else ("--threads", "1")
    assert _run(script, *args).strip()


def test_bench_transport_reports_every_ratio():
    out = _run("bench_transport.py", "--threads", "1", "--patterns", "40")
    assert out.count("ratio") == 4 and "implied training" in out, out


def test_bench_threads_reports_each_load_and_thread_count():
    out = _run("bench_threads.py", "--patterns", "32", "--batch", "16", "--reps", "1")
    assert "idle" in out and "busy" in out and "ratio" in out, out


def test_bench_denoiser_em_reports_both_paths_against_the_floor():
    out = _run("bench_denoiser_em.py", "--frames", "40", "--steps", "3")
    assert out.count("× floor") == 6 and "batched / one by one" in out, out


def test_bench_device_times_the_epoch_and_the_step_on_the_cpu_without_a_gpu():
    out = _run("bench_device.py", "--device", "cpu", "--patterns", "40", "--batch", "8")
    assert "Eq. 1 epoch" in out and "step, batch 8" in out and "left out" in out, out


def test_bench_device_times_the_search_with_trained_models(tmp_path):
    from _p1_synthetic import make_dataset
    from anticipation.denoise.patches import PatchDenoiser
    from anticipation.models.pixel_mlp import PixelForwardModel

    data = make_dataset(np.random.default_rng(0), n_sequences=12, steps=4)
    PixelForwardModel(epochs=2, progress=False, seed=0).fit(data).save(tmp_path / "forward")
    PatchDenoiser(units_per_patch=40, t_max_per_unit=20, n_iter=2, progress=False).fit(
        data.frames
    ).save(tmp_path / "denoiser")
    out = _run(
        "bench_device.py",
        "--device",
        "cpu",
        "--patterns",
        "40",
        "--batch",
        "8",
        "--forward",
        str(tmp_path / "forward"),
        "--denoiser",
        str(tmp_path / "denoiser"),
        "--depth",
        "2",
    )
    assert "recursive search to depth 2, 16 set-ups" in out and "steps computed" in out, out
