"""benchmarks/bench_drive.py prints issue 16's cycle beside the per-step cost (nothing is timed)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_drive.py"


def test_bench_drive_prints_the_full_horizon_cycle_beside_the_step_and_the_target():
    res = subprocess.run(
        [sys.executable, str(BENCH), "--threads", "1", "--horizon", "3", "--repeat", "1"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    lines = res.stdout.splitlines()
    for batch in (1, 3):
        base = [line for line in lines if f"baseline, batch {batch}: one anticipation step" in line]
        assert len(base) == 1 and "3 chained steps (the bare rollout)" in base[0], res.stdout
    full = [line for line in lines if "cycle (" in line and "per anticipation step" in line]
    assert len(full) == 2, res.stdout  # P1's rules alone, and the batch of 3 candidate plans
    assert "full horizon (3 prediction steps, verdicts ignored)" in res.stdout
    for line in full:
        assert "ratio to 3 x step" in line and "to the bare rollout" in line
        assert "target <= 50 ms: " in line
    assert sum("target <= 50 ms: " in line for line in lines) == 4, res.stdout
