"""Peak memory of ``import-bag`` against the recording's length: it must not grow (issue 18).

Writes two ROS 2 bags with ``rosbags`` (a 640 x 480 camera at 5 Hz by default: a bright mirror
disc with a red brick, Twist commands alternating every 10 s) that differ only in length, then
imports each in a fresh Python process with the default sensing built from the camera geometry
(as ``anticipation import-bag --center U,V --mirror-radius R`` does) and reports that process's
peak resident memory (``ru_maxrss``) above its baseline after the library's imports. The
streaming importer reads the bag in two passes and holds only a few images plus the output, so
the growth is flat (ratio near 1) while the raw images grow by the length ratio; the former
importer held every raw image (1.5 x the raw size). Usage::

    .venv/bin/python benchmarks/bench_bag_memory.py [--frames 101 401] [--size 480 640]
        [--kind retina|sectors]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

T0 = 1_700_000_000
CAM_HZ = 5.0


def _maxrss_mb() -> float:
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss / 2**20 if sys.platform == "darwin" else rss / 2**10  # bytes on macOS, else KiB


def disc_of(h: int, w: int) -> tuple[float, float, float]:
    """The mirror disc ``(u, v, radius)`` in pixels: off the image centre, inside the image."""
    r = 0.42 * min(h, w)
    return (w / 2 + 0.05 * w + 0.5, h / 2, r)


def frames(h: int, w: int) -> list[np.ndarray]:
    """Seven camera frames (grey floor levels differ) the bag cycles through."""
    u0, v0, r = disc_of(h, w)
    vv, uu = np.mgrid[0:h, 0:w]
    inside = np.hypot(uu - u0, vv - v0) <= r
    brick = inside & (np.abs(uu - u0) < r / 4) & (vv < v0 - r / 2)
    out = []
    for k in range(7):
        img = np.zeros((h, w, 3), np.uint8)
        img[inside] = 150 + k
        img[brick] = (200, 30, 30)
        out.append(img.reshape(-1))
    return out


def write_bag(path: Path, n_frames: int, h: int, w: int) -> None:
    """A ROS 2 bag of ``n_frames`` images at 5 Hz and Twist commands at 5 Hz."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    from anticipation.explore.rosbag import W_EFF

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    images = frames(h, w)
    with Writer(path, version=9) as writer:
        c_img = writer.add_connection("/cam", "sensor_msgs/msg/Image", typestore=ts)
        c_cmd = writer.add_connection("/cmd_vel", "geometry_msgs/msg/Twist", typestore=ts)
        v3 = T["geometry_msgs/msg/Vector3"]
        for k in range(n_frames):
            t = k / CAM_HZ
            ns = int(round((T0 + t) * 1e9))
            stamp = T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
            header = T["std_msgs/msg/Header"](stamp=stamp, frame_id="cam")
            msg = T["sensor_msgs/msg/Image"](
                header=header,
                height=h,
                width=w,
                encoding="rgb8",
                is_bigendian=0,
                step=w * 3,
                data=images[k % 7],
            )
            writer.write(c_img, ns, ts.serialize_cdr(msg, "sensor_msgs/msg/Image"))
            vl, vr = (40.0, 40.0) if (t // 10) % 2 == 0 else (-20.0, 20.0)
            twist = T["geometry_msgs/msg/Twist"](
                linear=v3(x=(vl + vr) / 2000.0, y=0.0, z=0.0),
                angular=v3(x=0.0, y=0.0, z=(vr - vl) / 1000.0 / W_EFF),
            )
            cmd = ts.serialize_cdr(twist, "geometry_msgs/msg/Twist")
            writer.write(c_cmd, ns + 10_000_000, cmd)


def child(bag: str, out: str, kind: str, h: int, w: int) -> None:
    """One import in this (fresh) process; prints the peak RSS before and after, in MB."""
    import warnings

    from anticipation.explore.dataset import load_dataset
    from anticipation.explore.rosbag import CameraGeometry, import_bag

    u, v, r = disc_of(h, w)
    geometry = CameraGeometry.build(center_px=(u, v), mirror_radius_px=r)
    before = _maxrss_mb()
    start = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        import_bag(bag, "/cam", "/cmd_vel", out, kind=kind, geometry=geometry, progress=False)
    seconds = time.perf_counter() - start
    after = _maxrss_mb()
    ds = load_dataset(out)
    report = {"before_mb": before, "after_mb": after, "seconds": seconds}
    report |= {"patterns": ds.n_patterns, "frames": ds.n_frames, "warnings": len(caught)}
    print(json.dumps(report))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, nargs=2, default=(101, 401), metavar=("SHORT", "LONG"))
    p.add_argument("--size", type=int, nargs=2, default=(480, 640), metavar=("HEIGHT", "WIDTH"))
    p.add_argument("--kind", choices=("retina", "sectors"), default="retina")
    p.add_argument("--child", nargs=3, metavar=("BAG", "OUT", "KIND"), help=argparse.SUPPRESS)
    args = p.parse_args()
    h, w = args.size
    if args.child:
        child(*args.child, h, w)
        return
    short, long = args.frames
    if not 2 <= short < long:
        p.error("--frames: 2 <= SHORT < LONG")
    rows = {}
    with tempfile.TemporaryDirectory(prefix="bench_bag_memory_") as tmp:
        for n in (short, long):
            bag = Path(tmp) / f"bag{n}"
            start = time.perf_counter()
            write_bag(bag, n, h, w)
            wrote = time.perf_counter() - start
            cmd = [sys.executable, __file__, "--size", str(h), str(w)]
            cmd += ["--child", str(bag), str(Path(tmp) / f"out{n}.h5"), args.kind]
            res = subprocess.run(cmd, capture_output=True, text=True, check=False)
            if res.returncode != 0:
                sys.exit(f"import of the {n}-frame bag failed:\n{res.stderr[-2000:]}")
            rows[n] = json.loads(res.stdout.strip().splitlines()[-1]) | {"write_s": wrote}
    print(f"import-bag peak memory, {w} x {h} rgb8 at {CAM_HZ:g} Hz, kind {args.kind}")
    print(
        f"{'frames':>7} {'raw MB':>8} {'baseline MB':>12} {'peak MB':>8} {'growth MB':>10} "
        f"{'patterns':>9} {'import s':>9}"
    )
    for n, r in rows.items():
        raw = n * h * w * 3 / 1e6
        growth = r["after_mb"] - r["before_mb"]
        print(
            f"{n:>7} {raw:>8.0f} {r['before_mb']:>12.1f} {r['after_mb']:>8.1f} {growth:>10.1f} "
            f"{r['patterns']:>9} {r['seconds']:>9.1f}"
        )
    g = [max(rows[n]["after_mb"] - rows[n]["before_mb"], 0.1) for n in (short, long)]
    print(
        f"raw ratio {long / short:.2f}; peak-growth ratio {g[1] / g[0]:.2f} "
        "(streaming: near 1; holding every raw image: near the raw ratio)"
    )


if __name__ == "__main__":
    main()
