"""Issue 17's GPU targets on the device torch offers, beside the CPU in the same run.

Three workloads, each timed on ``--device`` (default ``auto``: a GPU where torch sees one) and on
the CPU, the baseline:

* one paper-scale Eq. 1 training epoch: the hand-written loss and gradients of
  :meth:`PixelForwardModel._loss_and_packed_grad` over ``--patterns`` (P1: 9 443) random
  patterns, then one RPROP step (target on a GPU: ≤ 50 ms, so 2 000 epochs in under 2 min);
* one anticipation step (Eq. 1 forward model + P1's denoiser, 64 units per tile, q = 5) of a
  batch of ``--batch`` (4 096) images (target: ≤ 5 µs per image);
* P1's recursive search (§4.3) swept to depth 10 from the camera images of the 16 shipped
  dead-end set-ups (target: ≤ 5 s). Its tree depends on what the models predict, so it is
  timed only with trained models (``--forward DIR --denoiser DIR``, e.g. from a ``reproduce``
  cache); with the random weights of the other two workloads it is left out.

A device is timed after one warm-up call, with ``torch.cuda.synchronize`` around each timing.
This is the script to run when a GPU is lent (``device`` tool): one run prints every figure
issue 17 asks for with the device it ran on; on a machine without a GPU it times the CPU alone.

Usage: ``.venv/bin/python benchmarks/bench_device.py [--device auto] [--threads 2]
[--patterns 9443] [--batch 4096] [--forward DIR --denoiser DIR] [--depth 10]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from bench_anticipation import make_denoiser, make_forward
from bench_training import _Data

from anticipation.device import resolve_device
from anticipation.models.pixel_mlp import PixelForwardModel
from anticipation.models.training import Rprop

TARGETS = {"epoch": 0.050, "step": 5e-6, "search": 5.0}
"""Issue 17's GPU targets: seconds per epoch, per image of a step, per search sweep."""


def _timed(fn, device: torch.device, repeat: int = 3) -> float:
    """Best wall time (s) of ``fn`` over ``repeat`` calls after one warm-up, synchronised."""

    def sync() -> None:
        if device.type == "cuda":
            torch.cuda.synchronize(device)

    fn()
    sync()
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        sync()
        best = min(best, time.perf_counter() - t)
    return best


def epoch_seconds(patterns: int, device: torch.device) -> float:
    """One paper-scale training epoch (loss, gradients, RPROP step) on ``device``."""
    data = _Data(patterns, np.random.default_rng(0))
    model = PixelForwardModel(epochs=0, skip_tol=0.0, progress=False).fit(data, device=device)
    tiles = model._make_tiles(data.frames, data.src, data.dst, data.commands)
    packed = model._pack()
    opt = Rprop(packed)

    def epoch() -> None:
        _, grads = model._loss_and_packed_grad(tiles, packed)
        opt.step(grads)

    return _timed(epoch, device)


def step_seconds_per_image(batch: int, device: torch.device) -> float:
    """One anticipation step (forward + denoise) of ``batch`` images, per image."""
    rng = np.random.default_rng(0)
    fwd = make_forward(rng).to(device)
    den = make_denoiser(rng, 64, 5).to(device)
    images = torch.rand(batch, 40, 40, device=device)
    commands = (torch.rand(batch, 2, device=device) * 120 - 60).round()
    return _timed(lambda: den.transform(fwd.predict(images, commands)), device) / batch


def search_seconds(
    forward: str, denoiser: str, device: torch.device, depth: int = 10
) -> tuple[float, int]:
    """The recursive-search sweep to ``depth`` over the 16 dead-end set-ups; (seconds, steps)."""
    from anticipation.sensing.retina import Retina
    from anticipation.simulate import load_anticipator
    from anticipation.simulate.plans import retina_sectors
    from anticipation.simulate.search import RecursiveSearch
    from anticipation.world.pioneer import PioneerWorld
    from anticipation.world.scene import load_scene, shipped_scene_paths

    images, retina = [], None
    for path in sorted(shipped_scene_paths("p1-deadend")):
        world = PioneerWorld(load_scene(path), seed=0)
        retina = retina or Retina(world.camera)
        images.append(retina.process(world.observe()))
    ant = load_anticipator(forward, denoiser)
    ant.forward.to(device)
    ant.denoiser.to(device)
    start = torch.as_tensor(np.stack(images), dtype=torch.float32, device=device)
    sectors = retina_sectors(center=retina.robot_center)
    out: dict = {}

    def sweep() -> None:
        out.update(RecursiveSearch().sweep(ant, start, sectors, range(depth + 1)))

    seconds = _timed(sweep, device, repeat=1)
    return seconds, int(np.sum(out[depth].computed_steps))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="auto")
    ap.add_argument("--threads", type=int, default=2, help="torch threads on the CPU")
    ap.add_argument("--patterns", type=int, default=9443)
    ap.add_argument("--batch", type=int, default=4096)
    ap.add_argument("--forward", help="a trained forward-model directory (for the search)")
    ap.add_argument("--denoiser", help="a trained denoiser directory (for the search)")
    ap.add_argument("--depth", type=int, default=10, help="the search's depth (issue 17: 10)")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    dev = resolve_device(args.device, where="bench_device")
    cpu = torch.device("cpu")
    name = torch.cuda.get_device_name(dev) if dev.type == "cuda" else "CPU"
    print(f"device {dev} ({name}); CPU baseline with {args.threads} threads")
    devices = [dev] if dev == cpu else [dev, cpu]
    rows = [
        (
            "epoch",
            f"Eq. 1 epoch, {args.patterns} patterns",
            "s",
            1.0,
            lambda d: epoch_seconds(args.patterns, d),
        ),
        (
            "step",
            f"step, batch {args.batch}",
            "µs/image",
            1e6,
            lambda d: step_seconds_per_image(args.batch, d),
        ),
    ]
    if args.forward and args.denoiser:
        steps: dict[str, int] = {}

        def search(d: torch.device) -> float:
            seconds, steps[str(d)] = search_seconds(args.forward, args.denoiser, d, args.depth)
            return seconds

        label = f"recursive search to depth {args.depth}, 16 set-ups"
        rows.append(("search", label, "s", 1.0, search))
    else:
        print("recursive search: left out (needs --forward and --denoiser, trained models)")
    for key, label, unit, scale, fn in rows:
        seconds = {str(d): fn(d) for d in devices}
        here = seconds[str(dev)]
        line = f"{label:44s} {dev.type}: {here * scale:10.2f} {unit}"
        if dev != cpu:
            base = seconds["cpu"]
            line += f"   cpu: {base * scale:10.2f} {unit}   speed-up {base / here:6.1f}x"
        if dev.type == "cuda":
            line += f"   target <= {TARGETS[key] * scale:g} {unit}: {here <= TARGETS[key]}"
        print(line)
    if "search" in [r[0] for r in rows]:
        print(f"search: prediction steps computed per device {steps} (P1: 8 001 at depth 10)")


if __name__ == "__main__":
    main()
