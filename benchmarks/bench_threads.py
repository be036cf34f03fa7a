"""Torch threads for this project's kernels, idle and beside a competing busy process (issue 17).

Measures, interleaved and in one run, a quick Eq. 1 training epoch (:meth:`PixelForwardModel.
_loss_and_packed_grad` plus one RPROP step) and one batch-256 anticipation step
(:meth:`PixelForwardModel.predict`) with

* one torch thread (the project's default, :data:`anticipation.device.DEFAULT_THREADS`: the
  baseline every ratio is against),
* torch's own default thread count (one per core),

first on an idle machine and then beside a busy process that this benchmark spawns (a Python
loop: one core's worth of load). It prints each time and its ratio to the one-thread idle
baseline; a competing process should cost at most about its share of the cores (one thread:
≈ 1 ×). Beside them, in the same run, the issue-17 CPU bounds: the batch-256 step against its
FLOP bound per image (target ≤ 2 ×) and a one-image step against the memory-bandwidth bound of
reading its weights (target ≤ 1.2 ×), both at one thread.

Other processes on a shared machine change every figure; the ratios within one run are what
counts. Usage: ``.venv/bin/python benchmarks/bench_threads.py [--patterns 300] [--reps 2]``.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

import numpy as np
import torch

from anticipation.device import DEFAULT_THREADS, usable_cpus
from anticipation.models.pixel_mlp import PixelForwardModel
from anticipation.models.training import Rprop


class _Data:
    def __init__(self, n: int, rng: np.random.Generator) -> None:
        self.frames = rng.random((n + 1, 40, 40), dtype=np.float32)
        self.src = np.arange(n)
        self.dst = np.arange(1, n + 1)
        self.commands = rng.choice(np.arange(-60, 61, 20), (n, 2)).astype(np.float32)
        self.sequence = np.arange(n)


def _best(fn, reps: int) -> float:
    """Median wall time of ``reps`` calls (one warm-up call first)."""
    fn()
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def gemm_rate() -> float:
    """float32 GEMM FLOP/s at the current thread count (best of five)."""
    a, b = torch.randn(1024, 1024), torch.randn(1024, 1024)
    a @ b
    best = float("inf")
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(3):
            a @ b
        best = min(best, (time.perf_counter() - t) / 3)
    return 2 * 1024**3 / best


def bandwidth() -> float:
    """Bytes/s of reading a 256 MB tensor once (a sum: read-only, like reading weights)."""
    x = torch.ones(64 * 1024 * 1024)
    x.sum()
    best = float("inf")
    for _ in range(5):
        t = time.perf_counter()
        x.sum()
        best = min(best, time.perf_counter() - t)
    return x.numel() * 4 / best


def busy_process() -> subprocess.Popen:
    """A competing process: a Python loop that keeps one core busy until it is terminated."""
    return subprocess.Popen([sys.executable, "-c", "while True:\n    pass"])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--patterns", type=int, default=300, help="training patterns of the epoch")
    ap.add_argument("--batch", type=int, default=256, help="images of the anticipation step")
    ap.add_argument("--reps", type=int, default=2, help="timed repetitions per condition")
    args = ap.parse_args()
    torch_default = torch.get_num_threads()  # before anything sets it: torch's own choice
    rng = np.random.default_rng(0)
    data = _Data(args.patterns, rng)
    model = PixelForwardModel(epochs=0, skip_tol=0.0, progress=False).fit(data, device="cpu")
    tiles = model._make_tiles(data.frames, data.src, data.dst, data.commands)
    packed = model._pack()
    opt = Rprop(packed)
    imgs = torch.from_numpy(rng.random((args.batch, 40, 40), dtype=np.float32))
    cmds = torch.from_numpy(rng.choice(np.arange(-60, 61, 20), (args.batch, 2)).astype("f4"))

    def epoch() -> None:
        _, grads = model._loss_and_packed_grad(tiles, packed)
        opt.step(grads)

    def step() -> None:
        model.predict(imgs, cmds)

    counts = sorted({DEFAULT_THREADS, torch_default})
    results: dict[tuple[str, int], tuple[float, float]] = {}
    busy = None
    try:
        for load in ("idle", "busy"):
            if load == "busy":
                busy = busy_process()
                time.sleep(0.5)
            for n in counts:  # interleaved: the thread counts alternate within each load
                torch.set_num_threads(n)
                results[(load, n)] = (_best(epoch, args.reps), _best(step, args.reps))
    finally:
        if busy is not None:
            busy.terminate()
            busy.wait()
    torch.set_num_threads(DEFAULT_THREADS)
    base_e, base_s = results[("idle", DEFAULT_THREADS)]
    print(
        f"usable cores {usable_cpus()}; torch's default threads {torch_default}; "
        f"{args.patterns} patterns x {int(model.active_.sum())} pixels; batch {args.batch}"
    )
    print("load  threads   Eq.1 epoch (s)  ratio   batch step (ms)  ratio")
    for (load, n), (e, s) in results.items():
        print(
            f"{load:5s} {n:7d}   {e:14.3f}  {e / base_e:5.2f}x  {s * 1e3:15.2f}  {s / base_s:5.2f}x"
        )
    # the CPU bounds of issue 17, at one thread and idle (the busy process has ended)
    rate = gemm_rate()
    n_p = int(model.active_.sum())
    flop_img = n_p * (2 * model.n_inputs * model.n_hidden + 2 * model.n_hidden)
    per_img = base_s / args.batch
    print(
        f"batch {args.batch}: {per_img * 1e6:.1f} us per image; FLOP bound at "
        f"{rate / 1e9:.1f} GFLOP/s {flop_img / rate * 1e6:.1f} us; ratio "
        f"{per_img / (flop_img / rate):.2f}x (target <= 2x)"
    )
    one = _best(lambda: model.predict(imgs[:1], cmds[:1]), max(args.reps, 5) * 4)
    weights = sum(t.numel() * 4 for t in (model.weights_in_, model.bias_in_, model.weights_out_))
    bw = bandwidth()
    print(
        f"one image: {one * 1e6:.0f} us; reading {weights / 1e6:.2f} MB of weights at "
        f"{bw / 1e9:.1f} GB/s takes {weights / bw * 1e6:.0f} us; ratio {one / (weights / bw):.2f}x "
        "(target <= 1.2x)"
    )
    idle_def = results[("idle", torch_default)][0]
    busy_one, busy_def = results[("busy", DEFAULT_THREADS)][0], results[("busy", torch_default)][0]
    print(
        f"a busy process costs the epoch {busy_one / base_e:.2f}x at {DEFAULT_THREADS} thread "
        f"and {busy_def / idle_def:.2f}x at {torch_default} threads (its share of "
        f"{usable_cpus()} cores: {usable_cpus() / max(1, usable_cpus() - 1):.2f}x at most)"
    )


if __name__ == "__main__":
    main()
