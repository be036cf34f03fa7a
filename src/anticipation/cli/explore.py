"""Commands of the ``explore`` area: ``collect`` and ``import-bag``.

::

    anticipation collect PROTOCOL --out FILE [--scale tiny|quick|paper] [--seed N]
                         [--workers N] [--figure PNG] [--keep-rgb] [--no-resume] [--force]
    anticipation import-bag BAG --image-topic T --cmd-topic T --out FILE [--kind retina|sectors]
                         [--camera JSON] [--center U,V --mirror-radius PX] [--robot-center U,V]
                         [--radial-range PX] [--obstacle red|dark] [--executed-topic T]
                         [--segment-by command|executed] [--cmd-tolerance MM_S]
                         [--cmd-timeout S] [--w-eff M] [--stamps auto|header|receive]
                         [--typestore STORE] [--interval S] [--settle S] [--wheel-units U]
                         [--zero-velocity] [--figure PNG] [--force]

``import-bag`` is described step by step in ``docs/real-robot.md``; its warnings (clocks that
disagree, frames without any obstacle) are printed as ``anticipation: warning: ...`` lines.

An existing ``--out`` is replaced only with ``--force``; the output paths are checked before any
work. An interrupted ``collect`` keeps its finished chunks in ``OUT.partial/`` and the same
command resumes from them.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from anticipation.cli import _checks as C
from anticipation.explore import TYPESTORES  # numpy only: --help stays light
from anticipation.scales import SCALES

PROTOCOL_NAMES = ("p1", "p2-train", "p2-test")
"""``explore.protocols.PROTOCOLS``' names (a test keeps them equal; no import to build --help)."""
MAX_WORKERS = 256


def _collect(args: argparse.Namespace) -> int:
    C.check_out(args.out, "file", args.force)
    if args.figure:
        C.check_out(args.figure, "file", force=True, option="--figure")
    args.interrupt_message = (
        f"interrupted; the chunks collected so far are kept in {args.out}.partial/ and the same "
        "command resumes from them"
        if not args.no_resume
        else "interrupted; no partial files were left behind (--no-resume)"
    )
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


def _pixel_pair(text: str) -> tuple[float, float]:
    """An argparse ``type`` for ``U,V``: two finite pixel coordinates in [0, 100000]."""
    parts = text.split(",")
    try:
        u, v = (float(x) for x in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be U,V (two numbers, px); got {text!r}") from None
    if not all(0.0 <= x <= 1e5 for x in (u, v)):  # also refuses nan and inf
        raise argparse.ArgumentTypeError(f"must be U,V with each in [0, 100000] px; got {text!r}")
    return (u, v)


def _names(text: str) -> tuple[str, ...]:
    """An argparse ``type`` for ``NAME[,NAME...]`` (JointState joint names)."""
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise argparse.ArgumentTypeError(f"must be NAME[,NAME...]; got {text!r}")
    return names


def _geometry(args: argparse.Namespace):
    """The camera geometry from ``--camera`` and the geometry options (``None``: none given)."""
    from anticipation.explore.rosbag_geometry import CameraGeometry

    given = {
        "center_px": args.center,
        "mirror_radius_px": args.mirror_radius,
        "robot_center_px": args.robot_center,
        "radial_range_px": args.radial_range,
    }
    if args.camera is not None:
        return CameraGeometry.from_file(args.camera, **given)
    if all(v is None for v in given.values()):
        return None
    if args.center is None or args.mirror_radius is None:
        from anticipation.errors import ConfigError

        raise ConfigError(
            "--center and --mirror-radius are both needed without --camera (--robot-center and "
            "--radial-range refine them); `anticipation calibrate-mirror` estimates them"
        )
    return CameraGeometry.build(**{k: v for k, v in given.items() if v is not None})


def _import_bag(args: argparse.Namespace) -> int:
    C.check_out(args.out, "file", args.force)
    if args.figure:
        C.check_out(args.figure, "file", force=True, option="--figure")
    import warnings

    from anticipation.explore.dataset import load_dataset
    from anticipation.explore.rosbag import import_bag

    pairing = {
        "executed_topic": args.executed_topic,
        "interval_s": args.interval,
        "settle_s": args.settle,
        "time_tolerance_s": args.tolerance,
        "cmd_tolerance_mm_s": args.cmd_tolerance,
        "cmd_timeout_s": args.cmd_timeout,
        "segment_by": args.segment_by,
        "stamps": args.stamps,
        "typestore": args.typestore,
        "wheel_units": args.wheel_units,
        "w_eff": args.w_eff,
        "wheel_radius_m": args.wheel_radius,
        "left_joints": args.left_joints,
        "right_joints": args.right_joints,
        "add_zero_velocity": args.zero_velocity,
    }
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", UserWarning)
        try:
            out = import_bag(
                args.bag,
                args.image_topic,
                args.cmd_topic,
                args.out,
                kind=args.kind,
                geometry=_geometry(args),
                obstacle=args.obstacle,
                dark_level=args.dark_level,
                keep_rgb=args.keep_rgb,
                progress=not args.quiet,
                **pairing,
            )
        finally:
            for w in caught:
                print(f"anticipation: warning: {w.message}", file=sys.stderr)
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
                "clock": ds.metadata.get("clock", {}).get("clock"),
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
    p = commands.add_parser(
        "collect",
        help="run a paper's random-exploration protocol and write a dataset (HDF5)",
        description="Run one exploration protocol (p1: P1 §3.1, p2-train: P2 §2.2, p2-test: "
        "P2 §2.3) in the simulated Pioneer world and write the dataset atomically; an "
        "interrupted run resumes from OUT.partial/.",
    )
    p.add_argument(
        "protocol",
        choices=sorted(PROTOCOL_NAMES),
        metavar="PROTOCOL",
        help=f"one of {', '.join(PROTOCOL_NAMES)}",
    )
    p.add_argument("--out", required=True, type=Path, help="dataset file to write (.h5)")
    p.add_argument(
        "--scale",
        choices=SCALES,
        default="quick",
        help="amount of data: quick (default, e.g. p1 4 000 patterns), paper (P1: 9 443), tiny "
        "(smoke tests)",
    )
    C.add_seed(p, "the one seed of all randomness")
    p.add_argument(
        "--workers",
        type=C.int_in(1, MAX_WORKERS),
        default=1,
        help=f"parallel processes, 1..{MAX_WORKERS} (the same result for any number)",
    )
    p.add_argument("--figure", type=Path, help="also write the summary figure (PNG; replaced)")
    p.add_argument("--keep-rgb", action="store_true", help="store the raw camera frames too")
    p.add_argument(
        "--no-resume",
        action="store_true",
        help="start afresh: ignore OUT.partial/ and keep no chunks for a later resume",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    C.add_force(p)
    p.set_defaults(handler=_collect)

    b = commands.add_parser(
        "import-bag",
        help="turn a ROS 1/ROS 2 recording of a real robot into a dataset",
        description="Pair camera frames with wheel speeds at 2 s intervals inside sequences of "
        "constant commands, run them through the same sensing as the simulator and write the "
        "same dataset format. The bag is streamed; the camera geometry is checked on the first "
        "image. Step by step: docs/real-robot.md.",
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
    g = b.add_argument_group(
        "camera geometry",
        "where the mirror is in the frames (u = column, v = row, px); needed unless the frames "
        "are the simulated camera's 240 x 240; options override --camera's values",
    )
    g.add_argument(
        "--camera",
        type=Path,
        metavar="JSON",
        help="calibration file, e.g. written by `anticipation calibrate-mirror`",
    )
    g.add_argument("--center", type=_pixel_pair, metavar="U,V", help="image of the mirror axis")
    g.add_argument(
        "--mirror-radius",
        type=C.float_in(1.0, 1e5),
        metavar="PX",
        help="radius of the mirror's rim (px)",
    )
    g.add_argument(
        "--robot-center",
        type=_pixel_pair,
        metavar="U,V",
        help="floor point under the rotation axis (default: the mirror centre)",
    )
    g.add_argument(
        "--radial-range",
        type=C.float_in(1.0, 1e5),
        metavar="PX",
        help="camera radius mapped to the retina's edge (default 0.5625 x mirror radius, the "
        "simulated camera's share)",
    )
    g.add_argument(
        "--obstacle",
        choices=("red", "dark"),
        default="red",
        help="obstacle measure: red (the papers' red bricks; mono8 cameras are refused) or dark "
        "(grey level below --dark-level)",
    )
    g.add_argument(
        "--dark-level",
        type=C.float_in(1.0, 255.0),
        default=80.0,
        help="grey level (0-255) below which --obstacle dark sees an obstacle (default 80)",
    )
    sp = b.add_argument_group("speeds")
    sp.add_argument(
        "--executed-topic",
        help="measured speeds: the command kinds, nav_msgs/Odometry or a wheel "
        "sensor_msgs/JointState (default: executed = commands)",
    )
    sp.add_argument(
        "--segment-by",
        choices=("command", "executed"),
        default="command",
        help="cut sequences by the commands (default) or by the measured speeds, which then "
        "also label the patterns",
    )
    sp.add_argument(
        "--cmd-tolerance",
        type=C.float_in(0.0, 1000.0),
        default=1.0,
        metavar="MM_S",
        help="speeds within this of a sequence's first value (per wheel) continue it (mm/s, "
        "default 1); raise it for smoothed or teleoperated commands",
    )
    sp.add_argument(
        "--cmd-timeout",
        type=C.float_in(0.0, 3600.0),
        default=0.5,
        metavar="S",
        help="a sequence ends this long after its last message when the next is late, as a "
        "driver's watchdog stops the robot (s, default 0.5; 0 holds the last command)",
    )
    sp.add_argument(
        "--w-eff",
        type=C.float_in(0.01, 10.0),
        default=0.588,
        metavar="M",
        help="effective wheel separation for twist to wheel speeds (m, default 0.588: Pioneer "
        "2-AT)",
    )
    sp.add_argument(
        "--wheel-units",
        choices=("mm/s", "m/s"),
        default="mm/s",
        help="units of a multi-array wheel-speed topic",
    )
    sp.add_argument(
        "--wheel-radius",
        type=C.float_in(0.001, 5.0),
        default=0.1075,
        metavar="M",
        help="wheel radius for JointState velocities in rad/s (m, default 0.1075: Pioneer 2-AT)",
    )
    sp.add_argument(
        "--left-joints",
        type=_names,
        default=(),
        metavar="NAMES",
        help="JointState names of the left wheels (default: names containing 'left')",
    )
    sp.add_argument(
        "--right-joints",
        type=_names,
        default=(),
        metavar="NAMES",
        help="JointState names of the right wheels (default: names containing 'right')",
    )
    t = b.add_argument_group("timing")
    t.add_argument(
        "--interval",
        type=C.float_in(0.01, 3600.0),
        default=2.0,
        help="seconds between frames (default 2, P1)",
    )
    t.add_argument(
        "--settle",
        type=C.float_in(0.0, 3600.0),
        default=None,
        help="seconds from a command change to the first frame (default: interval)",
    )
    t.add_argument(
        "--tolerance",
        type=C.float_in(0.0, 60.0),
        default=0.1,
        help="largest frame offset from its sample time, and of the topics' clocks from each "
        "other (s, default 0.1)",
    )
    t.add_argument(
        "--stamps",
        choices=("auto", "header", "receive"),
        default="auto",
        help="time of a message: auto (header stamps when every topic's agree with the receive "
        "times, else receive times and a warning), header (refused when they disagree), receive",
    )
    b.add_argument(
        "--typestore",
        choices=TYPESTORES,
        default="ros2_humble",
        help="message types for bags without type definitions (ROS 2 Humble and older sqlite3 "
        "bags; default ros2_humble)",
    )
    b.add_argument(
        "--zero-velocity", action="store_true", help="add P1's zero-velocity pattern per sequence"
    )
    b.add_argument("--keep-rgb", action="store_true", help="store the used camera frames too")
    b.add_argument("--figure", type=Path, help="also write the summary figure (PNG; replaced)")
    b.add_argument("--quiet", action="store_true", help="no progress bar")
    C.add_force(b)
    b.set_defaults(handler=_import_bag)
