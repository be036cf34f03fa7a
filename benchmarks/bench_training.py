"""Wall time of one full-batch training epoch of P1's forward model, beside its baselines.

At paper scale (9 443 patterns, 1 600 pixels, 123–15–1 MLPs) one epoch is the hand-written
forward and backward pass of :meth:`PixelForwardModel._loss_and_packed_grad` (the packed
training layout that ``fit`` uses) plus one RPROP step. Beside
it, in the same run:

* the epoch's floating-point work (forward 2·123·15 + 2·15, backward 2·123·15 + small terms per
  pixel and pattern) divided by the measured float32 GEMM rate: the compute bound;
* autograd on ``unfold`` + batched matmul (the straightforward PyTorch formulation), timed on a
  slice of the patterns and scaled to the epoch;
* the rate the same GEMM library reaches on the epoch's own batched shapes (per pixel
  [16 × 128] · [128 × n] forward and [16 × n] · [n × 128] backward, the packed layout), counted
  in useful FLOP (15 × 123): how much of the gap to the square-GEMM bound is the shapes'.

Target (issue 4): the epoch within 2 × of its compute bound.

Usage: ``.venv/bin/python benchmarks/bench_training.py [--threads 2] [--patterns 9443]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from anticipation.models.pixel_mlp import PixelForwardModel
from anticipation.models.training import Rprop


class _Data:
    def __init__(self, n: int, rng: np.random.Generator) -> None:
        self.frames = rng.random((n + 1, 40, 40), dtype=np.float32)
        self.src = np.arange(n)
        self.dst = np.arange(1, n + 1)
        self.commands = rng.choice(np.arange(-60, 61, 20), (n, 2)).astype(np.float32)
        self.sequence = np.arange(n)


def autograd_epoch_seconds(model: PixelForwardModel, data: _Data, n: int) -> float:
    """Autograd with unfold + bmm on ``n`` patterns (seconds)."""
    w_in = model.weights_in_.clone().requires_grad_(True)
    b_in = model.bias_in_.clone().requires_grad_(True)
    w_out = model.weights_out_.clone().requires_grad_(True)
    b_out = model.bias_out_.clone().requires_grad_(True)
    x = torch.from_numpy(data.frames[data.src[:n]])[:, None]
    y = torch.from_numpy(data.frames[data.dst[:n]]).reshape(n, -1)
    m = torch.from_numpy(data.commands[:n]) / 60.0
    t = time.perf_counter()
    cols = torch.nn.functional.unfold(x, 11, padding=5)  # (n, 121, 1600)
    inp = torch.cat([cols, m[:, :, None].expand(n, 2, 1600)], 1).permute(2, 1, 0)  # (P,123,n)
    h = torch.sigmoid(torch.baddbmm(b_in[:, :, None], w_in, inp))
    out = torch.baddbmm(b_out[:, None, None], w_out[:, None, :], h)[:, 0, :]
    loss = 0.5 * ((out - y.T) ** 2).sum()
    loss.backward()
    return time.perf_counter() - t


def shape_rate(model: PixelForwardModel, n: int, reps: int = 20) -> float:
    """Useful FLOP/s of the epoch's batched GEMMs (one chunk of pixels, forward + backward)."""
    k = model.chunk_pixels
    h, kp = model._packed_shape()
    w, x = torch.randn(k, h, kp), torch.randn(k, kp, n)
    hid, g = torch.empty(k, h, n), torch.zeros(k, h, kp)
    best = float("inf")
    for _ in range(3):
        t = time.perf_counter()
        for _ in range(reps):
            torch.bmm(w, x, out=hid)
            g.baddbmm_(hid, x.transpose(1, 2))
        best = min(best, (time.perf_counter() - t) / reps)
    return 2 * 2 * k * n * model.n_hidden * model.n_inputs / best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--patterns", type=int, default=9443)
    ap.add_argument("--autograd-patterns", type=int, default=1000)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    rng = np.random.default_rng(0)
    data = _Data(args.patterns, rng)
    model = PixelForwardModel(epochs=0, skip_tol=0.0, progress=False).fit(data)
    n_p = int(model.active_.sum())
    tiles = model._make_tiles(data.frames, data.src, data.dst, data.commands)
    packed = model._pack()  # the training layout (see models/pixel_mlp.py)
    opt = Rprop(packed)
    a, b = torch.randn(1024, 1024), torch.randn(1024, 1024)
    a @ b
    best = float("inf")
    for _ in range(5):  # the machine's rate: the best of five trials (this machine is shared)
        t = time.perf_counter()
        for _ in range(5):
            a @ b
        best = min(best, (time.perf_counter() - t) / 5)
    rate = 2 * 1024**3 / best
    flops = args.patterns * n_p * (2 * 123 * 15 + 2 * 15 + 2 * 123 * 15 + 8 * 15)
    model._loss_and_packed_grad(tiles[:1], packed)
    times = []
    for _ in range(3):
        t = time.perf_counter()
        _, grads = model._loss_and_packed_grad(tiles, packed)
        opt.step(grads)
        times.append(time.perf_counter() - t)
    epoch = min(times)
    bound = flops / rate
    srate = shape_rate(model, min(model.tile_patterns, args.patterns))
    n_ag = min(args.autograd_patterns, args.patterns)
    ag = autograd_epoch_seconds(model, data, n_ag) * args.patterns / n_ag
    print(
        f"threads {args.threads}; GEMM {rate / 1e9:.1f} GFLOP/s; {args.patterns} patterns x "
        f"{n_p} pixels; {flops / 1e9:.1f} GFLOP per epoch"
    )
    print(f"hand-written epoch (loss, gradients, RPROP step): {epoch:8.2f} s")
    print(
        f"compute bound (FLOP / GEMM rate):                  {bound:8.2f} s   ratio "
        f"{epoch / bound:5.2f}x (target <= 2x)"
    )
    print(
        f"GEMM on the epoch's shapes: {srate / 1e9:.1f} useful GFLOP/s "
        f"({srate / rate:.2f} of the square rate); epoch / (FLOP / that rate): "
        f"{epoch / (flops / srate):5.2f}x (issue 17's target <= 1.3x)"
    )
    print(
        f"autograd unfold+bmm (scaled from {n_ag} patterns):  {ag:8.2f} s   "
        f"speed-up {ag / epoch:5.1f}x"
    )
    print(f"2 000 epochs at this speed:                        {2000 * epoch / 3600:8.2f} h")


if __name__ == "__main__":
    main()
