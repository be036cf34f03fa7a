"""The patch denoiser's EM (P1 §3.4): the 100 tile mixtures one by one, and batched.

On patches of P1-like images (the synthetic exploration frames of the tests' generator: dark
bricks on a bright floor, so tiles differ in how many non-blank patches they keep) at the quick
scale's sizes (1 500 frames, 30 EM steps, Neural Gas centres), for q = 0, 5 and 20:

* ``PatchDenoiser.fit``'s CPU path: each tile's :class:`MixturePPCA` fitted alone;
* :func:`~anticipation.denoise.mppca_batched.fit_many`: the tiles stacked in padded batches
  (``PatchDenoiser.fit``'s GPU path), on the same device here;
* the baseline both must pay: the 64 × 64 eigendecompositions alone (one per unit and EM step,
  as many as the fit makes), timed as one batched ``eigh`` of random covariances.

Printed: seconds per fit and each as a multiple of the eigendecomposition floor. No target is
stated for it. The synthetic frames keep fewer non-blank patches per tile than the simulator's
(412 units against 724 for the quick pipeline's own 1 500 frames), so per-tile overhead weighs
more here: on 2026-12-18 (AVX2 EPYC, one thread) batched / one by one was 0.58, 0.70 and 0.80
at q = 0, 5, 20 on these frames, but 0.87–0.93, 0.96 and 1.08 on the quick pipeline's frames
(``patches._batched_em``: why the CPU keeps the per-tile loop).

Usage: ``.venv/bin/python benchmarks/bench_denoiser_em.py [--threads 1] [--frames 1500]
[--steps 30]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch

from anticipation.denoise.mppca import MixturePPCA
from anticipation.denoise.mppca_batched import fit_many
from anticipation.denoise.patches import N_TILES, D, PatchDenoiser

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from _p1_synthetic import make_dataset  # noqa: E402  (the tests' P1-like frames)


def _mixtures(den: PatchDenoiser, per_tile: list[np.ndarray], q: int) -> list[MixturePPCA]:
    return [
        MixturePPCA(n_units=den.n_units_for(x.shape[0]), n_components=q, n_iter=den.n_iter)
        for x in per_tile
    ]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=1, help="torch threads (reproduce: 1)")
    ap.add_argument("--frames", type=int, default=1500, help="training frames (quick: 1 500)")
    ap.add_argument("--steps", type=int, default=30, help="EM steps (P1: 30)")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    rng = np.random.default_rng(0)
    frames = make_dataset(rng, n_sequences=args.frames // 5 + 1, steps=4).frames[: args.frames]
    den = PatchDenoiser(t_max_per_unit=300.0, n_iter=args.steps, progress=False)
    tiles, _ = den.training_patches(frames)
    live = [k for k in range(N_TILES) if tiles[k].shape[0]]
    per_tile = [tiles[k] for k in live]
    init = den.neural_gas_init(frames)
    centres = [init[k] for k in live]
    units = sum(den.n_units_for(x.shape[0]) for x in per_tile)
    print(
        f"threads {args.threads}; {len(frames)} frames, {len(live)} tiles with patches, "
        f"{units} units, {den.n_iter} EM steps"
    )
    a = rng.standard_normal((units, D, 2 * D))
    covs = torch.from_numpy(a @ a.transpose(0, 2, 1) / (2 * D))
    t = time.perf_counter()
    torch.linalg.eigh(covs)
    floor = (time.perf_counter() - t) * (den.n_iter + 1)
    print(f"{'eigendecompositions alone (floor)':38s} {floor:7.2f} s")
    for q in (0, 5, 20):
        t = time.perf_counter()
        fit_many(_mixtures(den, per_tile, q), per_tile, centres, batched=False)
        alone = time.perf_counter() - t
        t = time.perf_counter()
        fit_many(_mixtures(den, per_tile, q), per_tile, centres)
        batched = time.perf_counter() - t
        print(
            f"q = {q:2d}: one by one {alone:7.2f} s ({alone / floor:4.2f} × floor); "
            f"batched {batched:7.2f} s ({batched / floor:4.2f} × floor); "
            f"batched / one by one {batched / alone:4.2f}"
        )


if __name__ == "__main__":
    main()
