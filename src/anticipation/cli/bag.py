"""Commands for real recordings: ``calibrate-mirror``.

::

    anticipation calibrate-mirror BAG --image-topic T [--frames N] [--typestore STORE]
                                  [--out JSON] [--force]

Estimates the mirror's centre and rim radius from a recording's frames (the rim is the edge of
the bright disc) and prints them as JSON; ``--out`` writes the calibration file that
``import-bag --camera`` reads. ``docs/real-robot.md`` shows the whole import.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from anticipation.cli import _checks as C
from anticipation.cli.explore import TYPESTORES

MAX_FRAMES = 10_000


def _calibrate(args: argparse.Namespace) -> int:
    if args.out is not None:
        C.check_out(args.out, "file", args.force)
    from anticipation._atomic import write_text_atomic
    from anticipation.explore.rosbag_mirror import estimate_mirror

    cal = estimate_mirror(args.bag, args.image_topic, frames=args.frames, typestore=args.typestore)
    text = json.dumps(cal, indent=1) + "\n"
    if args.out is not None:
        write_text_atomic(args.out, text)
    print(json.dumps(cal))
    return 0


def register(
    commands: argparse._SubParsersAction,
    train: argparse._SubParsersAction,
    judge: argparse._SubParsersAction,
) -> None:
    """Add ``calibrate-mirror`` to the top-level sub-parsers."""
    p = commands.add_parser(
        "calibrate-mirror",
        help="estimate a recording's mirror centre and radius (for import-bag --camera)",
        description="Average frames spread over the recording, find the bright mirror disc "
        "and fit a circle to its rim (the image border, where the mirror may be cut off, is "
        "left out). Prints the calibration as JSON; --out writes the file import-bag --camera "
        "reads. Check it on a frame: the robot's centre (--robot-center) is not estimated.",
    )
    p.add_argument("bag", type=Path, help="ROS 1 .bag file or ROS 2 bag directory")
    p.add_argument("--image-topic", required=True, help="sensor_msgs/Image or CompressedImage")
    p.add_argument(
        "--frames",
        type=C.int_in(1, MAX_FRAMES),
        default=20,
        help=f"frames to average, spread over the recording (1..{MAX_FRAMES}, default 20)",
    )
    p.add_argument(
        "--typestore",
        choices=TYPESTORES,
        default="ros2_humble",
        help="message types for bags without type definitions (default ros2_humble)",
    )
    p.add_argument("--out", type=Path, help="calibration file to write (JSON)")
    C.add_force(p)
    p.set_defaults(handler=_calibrate)
