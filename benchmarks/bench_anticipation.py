"""Speed of one anticipation step (P1 forward model + patch denoiser) beside its baselines.

Measured in the same run, on this machine:

* ``forward``: :meth:`PixelForwardModel.predict` (the vectorised locally connected layer) of one
  image and of a batch of 256; :meth:`predict_expand` of one image under K = 1 024 commands;
* ``denoise``: :meth:`PatchDenoiser.transform` of one image and of 256 (P1's sizes: 100 tiles,
  ⟨m⟩ = 64 units, q = 5, d = 64);
* the novelty gate (``denoise/novelty.py``): a batch of 256 denoised with s² = 0.005, without
  and with the gate (which then weighs the same projections once more, at s² = 0), and their
  ratio;
* the same one-image step through the torch paths (``$ANTICIPATION_KERNELS=torch``) beside the
  fused CPU kernels that small batches take by default (``models/cpu_kernels.py``);
* baselines: the plain per-pixel loop over 1 600 small MLPs (:meth:`predict_loop`), the per-tile
  per-unit loop of Algorithm 1 (:meth:`transform_loop`), the dense matrix-multiply rate (float32
  1 024² GEMM) and the memory bandwidth (copy of 256 MB into a preallocated buffer).

Each figure is printed with its floating-point work as a fraction of the GEMM rate and (for
single images) its weight traffic as a fraction of the bandwidth. Weights are random (speed
does not depend on their values). Targets (issue 4, 2 cores): one image ≤ 2 ms per step, a batch
of 256 ≤ 200 µs per image, expansion ≤ 30 µs per candidate (forward part). P1: 0.05 s + 0.05 s
per step on an Athlon 1800+. Issue 17's, relative to this machine: one image's step ≤ 1.2 ×
the time to read its weights once at the copy bandwidth, a batch of 256 ≤ 2 × its FLOP at
the GEMM rate per image.

Usage: ``.venv/bin/python benchmarks/bench_anticipation.py [--threads 2] [--units 64]``.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import time

import numpy as np
import torch

from anticipation.denoise.mppca import MixturePPCA
from anticipation.denoise.novelty import novelty_thresholds
from anticipation.denoise.patches import N_TILES, D, PatchDenoiser
from anticipation.models.cpu_kernels import FUSED_MAX_BATCH, KERNELS_ENV, use_fused
from anticipation.models.pixel_mlp import PixelForwardModel


def best_of(fn, repeat: int = 5, number: int = 1) -> float:
    """Best wall time (s) per call over ``repeat`` rounds of ``number`` calls."""
    fn()
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t) / number)
    return min(times)


def gemm_rate() -> float:
    a, b = torch.randn(1024, 1024), torch.randn(1024, 1024)
    return 2 * 1024**3 / best_of(lambda: a @ b, 5, 3)


def bandwidth() -> float:
    src = torch.rand(64 * 1024 * 1024)
    dst = torch.empty_like(src)
    return 2 * src.numel() * 4 / best_of(lambda: dst.copy_(src), 5)


@contextlib.contextmanager
def torch_paths():
    """Run the block with ``$ANTICIPATION_KERNELS=torch`` (no fused CPU kernels)."""
    old = os.environ.get(KERNELS_ENV)
    os.environ[KERNELS_ENV] = "torch"
    try:
        yield
    finally:
        if old is None:
            del os.environ[KERNELS_ENV]
        else:
            os.environ[KERNELS_ENV] = old


def make_forward(rng: np.random.Generator) -> PixelForwardModel:
    m = PixelForwardModel(seed=0)
    m._set_structure(np.ones((40, 40), dtype=bool))
    m.constant_ = np.zeros((40, 40), np.float32)
    m._constant_flat = torch.zeros(1600)
    m._init_weights(1600, rng, torch.device("cpu"))
    return m


def make_denoiser(rng: np.random.Generator, units: int, q: int) -> PatchDenoiser:
    den = PatchDenoiser(n_components=q)
    den.mixtures_ = []
    for _ in range(N_TILES):
        mx = MixturePPCA(n_units=units, n_components=q)
        mx.means_ = rng.random((units, D))
        mx.components_ = np.linalg.qr(rng.standard_normal((units, D, q)))[0]
        mx.explained_variance_ = np.sort(rng.uniform(0.05, 0.5, (units, q)))[:, ::-1].copy()
        mx.noise_variance_ = rng.uniform(0.001, 0.01, units)
        mx.weights_ = np.full(units, 1 / units)
        mx.n_features_in_ = D
        den.mixtures_.append(mx)
    den.background_ = np.zeros((N_TILES, 16), np.float32)
    den.n_train_ = np.full(N_TILES, units * 100)
    den._pack()
    return den


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--units", type=int, default=64, help="units per tile (P1: <m> = 63.3)")
    ap.add_argument("--q", type=int, default=5)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    rng = np.random.default_rng(0)
    fwd = make_forward(rng)
    den = make_denoiser(rng, args.units, args.q)
    rate, bw = gemm_rate(), bandwidth()
    print(
        f"threads {args.threads}; GEMM {rate / 1e9:.1f} GFLOP/s; copy bandwidth {bw / 1e9:.2f} GB/s"
    )
    n_p = 1600
    f_flops = 2 * n_p * 15 * (123 + 1)  # per image: hidden layer + output
    d_flops = 2 * N_TILES * D * args.units * (args.q + 1)  # per image: the one matmul per tile
    f_bytes = sum(p.numel() for p in fwd._params()) * 4
    d_bytes = den._mats.numel() * 4
    img1 = torch.rand(1, 40, 40)
    cmd1 = torch.tensor([[25.0, -25.0]])
    img256 = torch.rand(256, 40, 40)
    cmd256 = torch.rand(256, 2) * 120 - 60
    cmd1024 = torch.rand(1024, 2) * 120 - 60
    rows = []
    kernels = "fused kernels" if use_fused(torch.device("cpu"), 1) else "torch paths (no Numba)"
    print(f"small batches (up to {FUSED_MAX_BATCH} images) take the {kernels}")

    def report(name: str, seconds: float, per: int, flops: float, traffic: float | None) -> None:
        us = seconds / per * 1e6
        frac_c = flops / (seconds / per) / rate
        frac_m = "" if traffic is None else f"{traffic / seconds / bw:6.1%} of bandwidth"
        rows.append((name, us))
        print(f"{name:42s} {us:10.1f} µs/image  {frac_c:6.1%} of GEMM rate  {frac_m}")

    t_f1 = best_of(lambda: fwd.predict(img1, cmd1), 7, 5)
    report("forward, 1 image", t_f1, 1, f_flops, f_bytes)
    t_floop = best_of(lambda: fwd.predict_loop(img1[0], cmd1[0]), 2)
    report("  baseline: per-pixel loop, 1 image", t_floop, 1, f_flops, f_bytes)
    t_d1 = best_of(lambda: den.transform(img1), 7, 5)
    report("denoise, 1 image", t_d1, 1, d_flops, d_bytes)
    t_dloop = best_of(lambda: den.transform_loop(img1[0]), 2)
    report("  baseline: per-tile per-unit loop, 1 image", t_dloop, 1, d_flops, d_bytes)
    t_s1 = best_of(lambda: den.transform(fwd.predict(img1, cmd1)), 7, 5)
    report("step (forward + denoise), 1 image", t_s1, 1, f_flops + d_flops, f_bytes + d_bytes)
    with torch_paths():
        t_s1_torch = best_of(lambda: den.transform(fwd.predict(img1, cmd1)), 7, 5)
    step_bytes = f_bytes + d_bytes
    report("  baseline: the torch paths, 1 image", t_s1_torch, 1, f_flops + d_flops, step_bytes)
    t_f256 = best_of(lambda: fwd.predict(img256, cmd256), 3)
    report("forward, batch 256", t_f256, 256, f_flops, None)
    t_d256 = best_of(lambda: den.transform(img256), 3)
    report("denoise, batch 256", t_d256, 256, d_flops, None)
    # the novelty gate (issue 15) with s² > 0: line 6 once more at s² = 0, from the same matmul
    den.novelty_thresholds_ = novelty_thresholds(den, torch.rand(64, 40, 40))
    t_n256 = best_of(lambda: den.transform(img256, prediction_noise=0.005), 3)
    report("denoise s² = 0.005, batch 256", t_n256, 256, d_flops, None)
    den.set_novelty_gate(0.99)
    t_g256 = best_of(lambda: den.transform(img256, prediction_noise=0.005), 3)
    report("  with the novelty gate, batch 256", t_g256, 256, d_flops, None)
    den.set_novelty_gate(None)
    t_s256 = best_of(lambda: den.transform(fwd.predict(img256, cmd256)), 3)
    report("step, batch 256", t_s256, 256, f_flops + d_flops, None)
    t_e = best_of(lambda: fwd.predict_expand(img1[0], cmd1024), 3)
    e_flops = 2 * n_p * 15 * (2 + 1)  # per candidate: motor weights + output layer
    report("forward expand, K = 1024 (per candidate)", t_e, 1024, e_flops, None)
    t_e_naive = best_of(lambda: fwd.predict(img1.expand(1024, 40, 40), cmd1024), 2)
    report("  baseline: batched predict of 1024 copies", t_e_naive, 1024, f_flops, None)
    print()
    print(f"speed-up forward vs per-pixel loop:           {t_floop / t_f1:8.1f}x")
    print(f"speed-up denoise vs per-tile per-unit loop:   {t_dloop / t_d1:8.1f}x")
    print(f"speed-up per image, batch 256 vs single:      {t_s1 / (t_s256 / 256):8.1f}x")
    print(f"speed-up expand vs batched copies:            {t_e_naive / t_e:8.1f}x")
    print(f"speed-up fused kernels vs torch paths, 1 image: {t_s1_torch / t_s1:6.2f}x ({kernels})")
    print(f"cost of the novelty gate, batch 256:          {t_g256 / t_n256:8.2f}x")
    print(
        f"targets: step 1 image {t_s1 * 1e3:.2f} ms (<= 2 ms: {t_s1 <= 2e-3}); "
        f"batch 256 {t_s256 / 256 * 1e6:.0f} µs/image (<= 200: {t_s256 / 256 <= 200e-6}); "
        f"expand {t_e / 1024 * 1e6:.1f} µs/candidate (<= 30: {t_e / 1024 <= 30e-6})"
    )
    # issue 17's machine-relative targets: one image against the time to read its weights
    # once at the copy bandwidth; a batch of 256 against its FLOP at the GEMM rate
    bw_ratio = t_s1 / ((f_bytes + d_bytes) / bw)
    flop_ratio = (t_s256 / 256) / ((f_flops + d_flops) / rate)
    print(
        f"issue 17: step 1 image {bw_ratio:.2f} x its bandwidth bound (<= 1.2: "
        f"{bw_ratio <= 1.2}); batch 256 {flop_ratio:.2f} x its FLOP bound per image "
        f"(<= 2: {flop_ratio <= 2})"
    )


if __name__ == "__main__":
    main()
