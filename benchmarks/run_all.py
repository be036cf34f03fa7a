"""Run every benchmark in this directory and print their reports one after another.

Each ``bench_*.py`` is a standalone script that measures its subject beside a baseline measured
in the same run and prints ratios (speed and memory targets live here, never in timed test
assertions). Usage::

    .venv/bin/python benchmarks/run_all.py            # all benchmarks
    .venv/bin/python benchmarks/run_all.py render     # only bench_render.py
    .venv/bin/python benchmarks/run_all.py threads    # only bench_threads.py

The scripts it runs (every ``bench_*.py`` here): anticipation, collect, drive, render,
threads (torch threads idle and beside a busy process, issue 17), training, transport,
denoiser_em (the tile mixtures' EM one by one and batched), device (issue 17's GPU targets beside
the CPU: the script to run when a GPU is lent).
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path


def main(argv: list[str]) -> int:
    """Run the selected benchmarks (all when ``argv`` is empty); return the worst exit status."""
    here = Path(__file__).resolve().parent
    scripts = sorted(here.glob("bench_*.py"))
    if argv:
        scripts = [s for s in scripts if any(a in s.stem for a in argv)]
    worst = 0
    for script in scripts:
        print(f"=== {script.name} ===", flush=True)
        t0 = time.perf_counter()
        rc = subprocess.call([sys.executable, str(script)])
        print(f"--- {script.name}: exit {rc}, {time.perf_counter() - t0:.1f} s\n", flush=True)
        worst = max(worst, rc)
    return worst


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
