"""Commands of the ``explore`` area: ``collect`` and ``import-bag``.

::

    anticipation collect PROTOCOL --out FILE [--scale tiny|quick|paper] [--seed N]
                         [--workers N] [--figure PNG] [--keep-rgb] [--no-resume]
    anticipation import-bag BAG --image-topic T --cmd-topic T --out FILE [--kind retina|sectors]
                         [--executed-topic T] [--interval S] [--settle S] [--wheel-units U]
                         [--zero-velocity] [--figure PNG]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def _collect(args: argparse.Namespace) -> int:
    from anticipation.explore.dataset import load_dataset
    from anticipation.explore.protocols import make_protocol

    overrides = {"keep_rgb": True} if args.keep_rgb else {}
    protocol = make_protocol(args.protocol, args.scale, **overrides)
    out = protocol.collect(
        args.out,
        args.seed,
        progress=not args.quiet,
        resume=not args.no_resume,
        workers=args.workers,
    )
    ds = load_dataset(out)
    stats = ds.metadata["stats"]
    if args.figure:
        from anticipation.explore.summary import summary_figure

        summary_figure(ds, args.figure)
    print(
        json.dumps(
            {
                "out": str(out),
                "hash": ds.content_hash,
                **{
                    k: stats[k]
                    for k in (
                        "patterns",
                        "zero_velocity_share",
                        "sequences",
                        "contacts",
                        "discarded",
                    )
                },
            }
        )
    )
    return 0


def _import_bag(args: argparse.Namespace) -> int:
    from anticipation.explore.dataset import load_dataset
    from anticipation.explore.rosbag import import_bag

    pairing = {
        "executed_topic": args.executed_topic,
        "interval_s": args.interval,
        "settle_s": args.settle,
        "time_tolerance_s": args.tolerance,
        "wheel_units": args.wheel_units,
        "add_zero_velocity": args.zero_velocity,
    }
    out = import_bag(
        args.bag,
        args.image_topic,
        args.cmd_topic,
        args.out,
        kind=args.kind,
        keep_rgb=args.keep_rgb,
        progress=not args.quiet,
        **pairing,
    )
    ds = load_dataset(out)
    if args.figure:
        from anticipation.explore.summary import summary_figure

        summary_figure(ds, args.figure)
    print(
        json.dumps(
            {
                "out": str(out),
                "hash": ds.content_hash,
                "patterns": ds.n_patterns,
                "frames": ds.n_frames,
            }
        )
    )
    return 0


def register(
    commands: argparse._SubParsersAction,
    train: argparse._SubParsersAction,
    judge: argparse._SubParsersAction,
) -> None:
    """Add ``collect`` and ``import-bag`` to the top-level sub-parsers."""
    from anticipation.explore.protocols import PROTOCOLS, SCALES

    p = commands.add_parser(
        "collect",
        help="run a paper's random-exploration protocol and write a dataset (HDF5)",
        description="Run one exploration protocol (p1: P1 §3.1, p2-train: P2 §2.2, p2-test: "
        "P2 §2.3) in the simulated Pioneer world and write the dataset atomically; an "
        "interrupted run resumes from OUT.partial/.",
    )
    p.add_argument(
        "protocol",
        choices=sorted(PROTOCOLS),
        metavar="PROTOCOL",
        help=f"one of {', '.join(PROTOCOLS)}",
    )
    p.add_argument("--out", required=True, type=Path, help="dataset file to write (.h5)")
    p.add_argument("--scale", choices=SCALES, default="quick", help="amount of data")
    p.add_argument("--seed", type=int, default=0, help="the one seed of all randomness")
    p.add_argument("--workers", type=int, default=1, help="parallel processes (same result)")
    p.add_argument("--figure", type=Path, help="also write the summary figure (PNG)")
    p.add_argument("--keep-rgb", action="store_true", help="store the raw camera frames too")
    p.add_argument("--no-resume", action="store_true", help="ignore/keep no checkpoints")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(handler=_collect)

    b = commands.add_parser(
        "import-bag",
        help="turn a ROS 1/ROS 2 recording of a real robot into a dataset",
        description="Pair camera frames with commanded wheel speeds at 2 s intervals, run them "
        "through the same sensing as the simulator and write the same dataset format.",
    )
    b.add_argument("bag", type=Path, help="ROS 1 .bag file or ROS 2 bag directory")
    b.add_argument("--image-topic", required=True, help="sensor_msgs/Image or CompressedImage")
    b.add_argument(
        "--cmd-topic",
        required=True,
        help="geometry_msgs/Twist(Stamped) or a [v_L, v_R] Float32/64MultiArray",
    )
    b.add_argument("--out", required=True, type=Path, help="dataset file to write (.h5)")
    b.add_argument(
        "--kind",
        choices=("retina", "sectors"),
        default="retina",
        help="P1 retina images or P2 sector distances",
    )
    b.add_argument("--executed-topic", help="measured wheel speeds (same message kinds)")
    b.add_argument("--interval", type=float, default=2.0, help="seconds between frames")
    b.add_argument(
        "--settle",
        type=float,
        default=None,
        help="seconds from a command change to the first frame (default: interval)",
    )
    b.add_argument(
        "--tolerance", type=float, default=0.1, help="largest frame offset from its sample time (s)"
    )
    b.add_argument(
        "--wheel-units",
        choices=("mm/s", "m/s"),
        default="mm/s",
        help="units of a multi-array wheel-speed topic",
    )
    b.add_argument(
        "--zero-velocity", action="store_true", help="add P1's zero-velocity pattern per sequence"
    )
    b.add_argument("--keep-rgb", action="store_true", help="store the raw camera frames too")
    b.add_argument("--figure", type=Path, help="also write the summary figure (PNG)")
    b.add_argument("--quiet", action="store_true", help="no progress bar")
    b.set_defaults(handler=_import_bag)
