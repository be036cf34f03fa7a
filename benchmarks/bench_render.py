"""Frames per second of the omnidirectional renderer plus sensing, beside a memory-copy baseline.

Measures, on one scene (a shipped P1 training arena when present, else P2's circle):

* ``render``: :meth:`OmniCamera.render` (240 x 240 RGB, ray cast, with noise);
* ``retina``: :meth:`Retina.process` on that frame (P1 40 x 40);
* ``sectors``: :meth:`SectorSensor.process` on that frame (P2 10 sectors);
* ``frontal x1000``: 1000 single-image :func:`frontal_sectors` calls (P1's per-step rule);
* ``frontal batch``: one :func:`frontal_sectors_batch` over 1000 images;
* baseline: ``np.copyto`` of a frame of the same size (memory bandwidth of this machine),
  measured in the same run; the report prints each time as a ratio to it, so that numbers from
  different machines compare.

Usage: ``.venv/bin/python benchmarks/bench_render.py [--frames N]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from anticipation.sensing.retina import Retina, frontal_sectors, frontal_sectors_batch
from anticipation.sensing.sectors import SectorSensor
from anticipation.world.omnicam import OmniCamera
from anticipation.world.scene import p2_circle_scene


def _scene():
    try:
        from anticipation.world.scene import load_scene, shipped_scene_paths

        paths = shipped_scene_paths("p1-train")
        if paths:
            return load_scene(paths[0])
    except Exception:  # noqa: BLE001 - fall back to the built-in scene
        pass
    return p2_circle_scene()


def _time(fn, repeats: int) -> float:
    fn()  # warm-up
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(repeats):
            fn()
        best = min(best, (time.perf_counter() - t0) / repeats)
    return best


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--frames", type=int, default=30, help="frames per timing (default 30)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    scene = _scene()
    cam = OmniCamera()
    retina = Retina(cam)
    sensor = SectorSensor(cam)
    rng = np.random.default_rng(0)
    frame = cam.render(scene, scene.robot, rng)
    dst = np.empty_like(frame)
    ret = retina.process(frame)
    center = retina.robot_center
    batch = np.repeat(ret[None], 1000, axis=0)
    batch_t = torch.from_numpy(batch)

    n = args.frames
    t_copy = _time(lambda: np.copyto(dst, frame), 200)
    t_render = _time(lambda: cam.render(scene, scene.robot, rng), n)
    t_retina = _time(lambda: retina.process(frame), n)
    t_sectors = _time(lambda: sensor.process(frame), n)
    t_all = _time(
        lambda: (retina.process(f := cam.render(scene, scene.robot, rng)), sensor.process(f)), n
    )
    t_front = _time(lambda: [frontal_sectors(ret, center) for _ in range(1000)], 2)
    t_fbatch = _time(lambda: frontal_sectors_batch(batch, center), 5)
    t_fbatch_t = _time(lambda: frontal_sectors_batch(batch_t, center), 5)

    print(f"scene: {scene.name} ({len(scene.bricks)} bricks), frame {frame.shape}, 1 thread")
    print(f"{'subject':<28}{'time':>12}{'per s':>12}{'x memcopy':>12}")
    rows = [
        ("baseline: memcopy of frame", t_copy),
        ("render", t_render),
        ("retina", t_retina),
        ("sectors", t_sectors),
        ("render + retina + sectors", t_all),
        ("frontal_sectors x1000", t_front),
        ("frontal batch 1000 (numpy)", t_fbatch),
        ("frontal batch 1000 (torch)", t_fbatch_t),
    ]
    for name, t in rows:
        print(f"{name:<28}{t * 1e3:>10.3f}ms{1.0 / t:>12.1f}{t / t_copy:>12.0f}")
    print(f"render + sensing: {1.0 / t_all:.1f} frames/s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
