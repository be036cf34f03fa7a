"""Time per collected pattern of each exploration protocol, beside a render+sense baseline.

The baseline is measured in the same run: rendering one camera frame in the protocol's scene and
sensing it (retina or sectors), which every pattern needs at least once. The ratio
(protocol time per pattern) / (baseline time per frame) shows the protocol's own overhead
(decisions, contacts that need an extra look, discarded intervals, the dataset assembly); the
projection multiplies the time per pattern by the paper's amount (9 443 P1 patterns, 5 466 P2
training patterns, 138 P2 test series = 966 patterns). Usage::

    .venv/bin/python benchmarks/bench_collect.py [--patterns N] [--workers W]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from anticipation.explore.protocols import PioneerFactory, make_protocol
from anticipation.sensing.retina import Retina
from anticipation.sensing.sectors import SectorSensor
from anticipation.world.omnicam import OmniCamera, p2_camera
from anticipation.world.scene import load_shipped

PAPER = {"p1": 9443, "p2-train": 5466, "p2-test": 966}
SCENE = {"p1": "p1-train/train-2", "p2-train": "p2-circle/circle", "p2-test": "p2-circle/circle"}
CAMERA = {"p1": OmniCamera, "p2-train": p2_camera, "p2-test": p2_camera}
"""Each protocol's own camera (P2's robot carries its own, ``sensing/sectors.py``): with P1's
camera P2's too-close thresholds block the robot in the circle."""


def baseline(camera: OmniCamera, name: str, n: int = 40) -> float:
    """Seconds to render and sense one frame in the protocol's scene (median of ``n``)."""
    sensor = Retina(camera) if name == "p1" else SectorSensor(camera)
    scene = load_shipped(SCENE[name])
    world = PioneerFactory(camera, 6.0)(scene, 0)
    rng = np.random.default_rng(0)
    times = []
    for _ in range(n):
        world.step(float(rng.choice([-40, 20, 40])), float(rng.choice([20, 40])), 0.5)
        t0 = time.perf_counter()
        sensor.process(world.observe())
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--patterns", type=int, default=300, help="patterns per protocol")
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(
        f"{'protocol':9s} {'patterns':>8s} {'s/pattern':>10s} {'baseline s/frame':>17s} "
        f"{'ratio':>6s} {'paper-scale projection':>23s}"
    )
    for name in ("p1", "p2-train", "p2-test"):
        camera = CAMERA[name]()
        base = baseline(camera, name)
        amount = (
            {"series": max(1, args.patterns // 7)}
            if name == "p2-test"
            else {"patterns": args.patterns}
        )
        protocol = make_protocol(name, "quick", camera=camera, **amount)
        t0 = time.perf_counter()
        ds = protocol.run(0, progress=False, workers=args.workers)
        per = (time.perf_counter() - t0) / ds.n_patterns
        proj = per * PAPER[name]
        print(
            f"{name:9s} {ds.n_patterns:8d} {per:10.4f} {base:17.4f} {per / base:6.2f} "
            f"{proj / 60:18.1f} min  (zero-velocity share "
            f"{ds.metadata['stats']['zero_velocity_share']:.2f}, contacts "
            f"{ds.metadata['stats']['contacts']})"
        )


if __name__ == "__main__":
    main()
