"""The transport forward model beside P1's Eq. 1, measured in the same run (issue 15).

* one anticipation step (forward model only) of a batch of 256 images under one command and
  under 256 random commands, per image;
* a level of a search tree: one image under K = 1 024 candidate commands (``predict_expand``),
  per candidate, with K distinct random commands;
* one full-batch training epoch on ``--patterns`` P1-like patterns (random frames, P1's
  exploration commands in sequences of four, the zero-velocity pattern of each sequence), and
  the paper-scale training time it implies (× the paper recipe's epochs), beside one epoch of
  Eq. 1's hand-written RPROP gradient on the same patterns.

Targets (issue 15): a batch-256 step and a K = 1 024 expansion ≤ 2 × Eq. 1's per image;
paper-scale training ≤ 15 min on 2 cores. Weights are random (speed does not depend on them).

Usage: ``.venv/bin/python benchmarks/bench_transport.py [--threads 2] [--patterns 9443]``.
"""

from __future__ import annotations

import argparse
import time
from types import SimpleNamespace

import numpy as np
import torch
from bench_anticipation import make_forward  # the same random Eq. 1 model

from anticipation.experiments.p1._pipeline import TRANSPORT_SIZES
from anticipation.explore.rules import p1_velocity_set
from anticipation.models.pixel_mlp import PixelForwardModel
from anticipation.models.transport import TransportForwardModel


def best_of(fn, repeat: int = 3) -> float:
    """Best wall time (s) of ``repeat`` calls after one warm-up call."""
    fn()
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def patterns(n: int, rng: np.random.Generator) -> SimpleNamespace:
    """P1-like patterns: sequences of a zero-velocity pattern then four moving intervals."""
    vset = p1_velocity_set().astype(np.float32)
    n_seq = max(1, n // 5)
    frames = (rng.random((n_seq * 5, 40, 40)) ** 4).astype(np.float32)
    src, dst, cmd, seq, step = [], [], [], [], []
    for s in range(n_seq):
        f0 = 5 * s
        c = vset[rng.integers(len(vset))]
        src.append(f0), dst.append(f0), cmd.append((0.0, 0.0)), seq.append(s), step.append(0)
        for k in range(4):
            src.append(f0 + k), dst.append(f0 + k + 1), cmd.append(c), seq.append(s)
            step.append(k + 2)
    return SimpleNamespace(
        frames=frames,
        src=np.array(src),
        dst=np.array(dst),
        commands=np.array(cmd, np.float32),
        sequence=np.array(seq),
        step=np.array(step),
    )


def random_transport(rng: np.random.Generator) -> TransportForwardModel:
    m = TransportForwardModel()
    m._set_structure(np.ones((40, 40), bool))
    m.constant_ = np.zeros((40, 40), np.float32)
    m._constant_flat = torch.zeros(1600)
    m.logits_ = torch.from_numpy(rng.standard_normal((1600, 122, 6)).astype(np.float32))
    m.appearance_ = torch.from_numpy(rng.random(1600).astype(np.float32))
    m.reaction_ = torch.from_numpy(rng.random(1600).astype(np.float32))
    return m


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--patterns", type=int, default=9443, help="training patterns (P1: 9 443)")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    rng = np.random.default_rng(0)
    eq1, tr = make_forward(rng), random_transport(rng)
    img256 = torch.rand(256, 40, 40)
    one_cmd = torch.tensor([[25.0, -25.0]]).expand(256, 2).contiguous()
    cmd256 = torch.rand(256, 2) * 120 - 60
    img1, cmd1024 = torch.rand(40, 40), torch.rand(1024, 2) * 120 - 60
    print(f"threads {args.threads}")
    rows = [
        ("step, batch 256, one command", lambda m: m.predict(img256, one_cmd), 256),
        ("step, batch 256, 256 commands", lambda m: m.predict(img256, cmd256), 256),
        ("expand, K = 1024 commands", lambda m: m.predict_expand(img1, cmd1024), 1024),
    ]
    for name, fn, per in rows:
        t_eq1 = best_of(lambda fn=fn: fn(eq1)) / per
        t_tr = best_of(lambda fn=fn: fn(tr)) / per
        print(
            f"{name:32s} Eq. 1 {t_eq1 * 1e6:8.1f} µs  transport {t_tr * 1e6:8.1f} µs  "
            f"ratio {t_tr / t_eq1:5.2f} (target <= 2)"
        )
    data = patterns(args.patterns, rng)
    train = TransportForwardModel(epochs=2, progress=False)
    t0 = time.perf_counter()
    train.fit(data)
    t_two = time.perf_counter() - t0
    one = TransportForwardModel(epochs=1, progress=False)
    t0 = time.perf_counter()
    one.fit(data)
    t_one = time.perf_counter() - t0
    epoch = t_two - t_one  # the setup (chains, groups, structure) cancels
    epochs = TRANSPORT_SIZES["paper"]["epochs"]
    eq1_fit = PixelForwardModel(epochs=0, progress=False)
    eq1_fit.fit(data)
    tiles = eq1_fit._make_tiles(data.frames, data.src, data.dst, data.commands)
    t_eq1 = best_of(lambda: eq1_fit.loss_and_grad(tiles), 1)
    print(
        f"training epoch on {len(data.src)} patterns: transport {epoch:.2f} s, Eq. 1 "
        f"{t_eq1:.2f} s (ratio {epoch / t_eq1:.2f}); setup {t_one - epoch:.1f} s"
    )
    total = t_one - epoch + epochs * epoch
    print(
        f"implied training of {epochs} epochs: {total / 60:.1f} min "
        f"(target <= 15 min at 9 443 patterns: {total <= 900})"
    )


if __name__ == "__main__":
    main()
