"""The two passes of ``import-bag`` over a bag, with validated options (see ``rosbag``).

:func:`options` checks the pairing options of :func:`~anticipation.explore.rosbag.read_bag_pairs`
and :func:`read` runs the import: the scan (speeds and image stamps; the first image is handed to
a callback that checks the camera), one clock, the pairing plan, then only the used frames, one at
a time, to a second callback. What it used is returned as JSON-ready metadata.
"""

from __future__ import annotations

import datetime
import os
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from anticipation.errors import ImportBagError
from anticipation.explore import _bag_pairing as P
from anticipation.explore import _bag_read as R
from anticipation.explore._bag_read import IMAGE_TYPES

W_EFF = 0.588
"""Effective skid-steer wheel separation of the Pioneer 2-AT (m).

P1 and P2 do not give it: it is the robot firmware's ``DiffConvFactor`` 0.0034 in ARIA/P2OS's
robot parameter file ``params/p2at.p``, i.e. ω = (v_R − v_L) / 0.588 m (larger than the track
width: the four wheels skid). ``--w-eff`` sets another robot's (``docs/real-robot.md``, "Speeds").
"""
INTERVAL_S = 2.0
"""The protocols' interval between two images (s), P1 §3.1, P2 §2.2."""
CMD_TIMEOUT_S = 0.5
"""Default command timeout (s): ROS 2 ``diff_drive_controller``'s ``cmd_vel_timeout``."""
WHEEL_RADIUS_M = 0.1075
"""Default wheel radius for ``JointState`` speeds (m): the Pioneer 2-AT's 21.5 cm wheels."""


def options(
    *,
    executed_topic: str | None = None,
    interval_s: float = INTERVAL_S,
    settle_s: float | None = None,
    time_tolerance_s: float = 0.1,
    cmd_tolerance_mm_s: float = 1.0,
    cmd_timeout_s: float | None = CMD_TIMEOUT_S,
    segment_by: str = "command",
    stamps: str = "auto",
    typestore: str = "ros2_humble",
    wheel_units: str = "mm/s",
    w_eff: float = W_EFF,
    wheel_radius_m: float = WHEEL_RADIUS_M,
    left_joints: tuple[str, ...] | list[str] = (),
    right_joints: tuple[str, ...] | list[str] = (),
    add_zero_velocity: bool = False,
) -> dict[str, Any]:
    """Validated pairing options (the keyword arguments of :func:`read_bag_pairs`)."""

    def bad(name: str, value: Any, allowed: str) -> ImportBagError:
        return ImportBagError(f"{name!r} = {value!r}; allowed: {allowed}")

    if wheel_units not in R.WHEEL_SCALE:
        raise bad("wheel_units", wheel_units, str(sorted(R.WHEEL_SCALE)))
    if segment_by not in ("command", "executed"):
        raise bad("segment_by", segment_by, "'command' or 'executed'")
    if segment_by == "executed" and executed_topic is None:
        raise ImportBagError("segment_by='executed' needs an executed topic (--executed-topic)")
    if stamps not in ("auto", "header", "receive"):
        raise bad("stamps", stamps, "'auto', 'header' or 'receive'")
    if not interval_s > 0:
        raise bad("interval_s", interval_s, "a number > 0 s")
    settle = interval_s if settle_s is None else float(settle_s)
    if not settle >= 0:
        raise bad("settle_s", settle_s, "a number >= 0 s")
    if not 0 <= time_tolerance_s < interval_s / 2:
        raise bad("time_tolerance_s", time_tolerance_s, f"a number in [0, {interval_s / 2:g}) s")
    if not 0 <= cmd_tolerance_mm_s < 1e4:
        raise bad("cmd_tolerance_mm_s", cmd_tolerance_mm_s, "a number in [0, 1e4) mm/s")
    timeout = None if cmd_timeout_s in (None, 0) else float(cmd_timeout_s)
    if timeout is not None and not 0 < timeout <= 3600:
        raise bad("cmd_timeout_s", cmd_timeout_s, "a number in (0, 3600] s, or 0/None (hold)")
    if not 0.01 <= w_eff <= 10:
        raise bad("w_eff", w_eff, "a number in [0.01, 10] m")
    if not 0.001 <= wheel_radius_m <= 5:
        raise bad("wheel_radius_m", wheel_radius_m, "a number in [0.001, 5] m")
    return {
        "executed_topic": executed_topic,
        "interval_s": float(interval_s),
        "settle_s": settle,
        "time_tolerance_s": float(time_tolerance_s),
        "cmd_tolerance_mm_s": float(cmd_tolerance_mm_s),
        "cmd_timeout_s": timeout,
        "segment_by": segment_by,
        "stamps": stamps,
        "typestore": typestore,
        "add_zero_velocity": bool(add_zero_velocity),
        "speed": R.SpeedOptions(
            w_eff=float(w_eff),
            wheel_units=wheel_units,
            wheel_radius_m=float(wheel_radius_m),
            left_joints=tuple(left_joints),
            right_joints=tuple(right_joints),
        ),
    }


def read(
    bag: str | os.PathLike,
    image_topic: str,
    cmd_topic: str,
    opts: dict[str, Any],
    on_first_image: Callable[[np.ndarray, bool], None],
    on_image: Callable[[int, int, np.ndarray, bool], None],
    progress: bool,
    on_plan: Callable[[P.Plan], None] | None = None,
) -> tuple[P.Plan, dict]:
    """Both passes over the bag: scan, plan, then the used frames.

    ``on_first_image(rgb, grey)`` runs on the first image during the scan, ``on_plan(plan)``
    after the pairing, ``on_image(position, message index, rgb, grey)`` for each used frame in
    message order.
    """
    bag = Path(bag)
    ex_topic = opts["executed_topic"]
    reader = R.open_bag(bag, opts["typestore"])
    try:
        types = {image_topic: R.check_topic(reader, bag, image_topic, IMAGE_TYPES)}
        types[cmd_topic] = R.check_topic(reader, bag, cmd_topic, R.CMD_TYPES)
        if ex_topic is not None:
            types[ex_topic] = R.check_topic(reader, bag, ex_topic, R.EXECUTED_TYPES)
        streams = R.scan(reader, types, image_topic, opts["speed"], on_first_image, progress)
        for topic in (image_topic, cmd_topic, ex_topic):
            if topic is not None and not streams[topic].receive_ns:
                raise ImportBagError(f"{bag}: topic {topic!r} has no messages")
        times, clock, notes = P.choose_clock(
            streams, opts["stamps"], opts["time_tolerance_s"], str(bag)
        )
        for note in notes:
            warnings.warn(note, UserWarning, stacklevel=3)
        origin = int(min(t.min() for t in times.values()))
        end = (max(int(t.max()) for t in times.values()) - origin) / 1e9

        def series(topic: str) -> tuple[np.ndarray, np.ndarray]:
            return (times[topic] - origin) / 1e9, np.asarray(streams[topic].values).reshape(-1, 2)

        cmd = series(cmd_topic)
        ex = series(ex_topic) if ex_topic is not None else None
        seg = ex if opts["segment_by"] == "executed" else cmd
        plan = P.plan(
            (times[image_topic] - origin) / 1e9,
            *seg,
            ex if opts["segment_by"] == "command" else None,
            interval=opts["interval_s"],
            settle=opts["settle_s"],
            time_tolerance=opts["time_tolerance_s"],
            tolerance=opts["cmd_tolerance_mm_s"],
            timeout=opts["cmd_timeout_s"],
            end=end,
            zero=opts["add_zero_velocity"],
        )
        if not np.any(plan.src != plan.dst):
            raise ImportBagError(
                f"{bag}: no pair of frames {opts['interval_s']:g} s apart under one constant "
                f"command (settle_s={opts['settle_s']:g}, time_tolerance_s="
                f"{opts['time_tolerance_s']:g}, cmd_tolerance_mm_s="
                f"{opts['cmd_tolerance_mm_s']:g}, cmd_timeout_s={opts['cmd_timeout_s']}); check "
                "the topics, the interval, the command timeout, and that the recording holds "
                "each command for a while"
            )
        if on_plan is not None:
            on_plan(plan)
        position = {int(m): i for i, m in enumerate(plan.frame_index)}
        conns = [c for c in reader.connections if c.topic == image_topic]
        for index, rgb, grey in R.iter_images(reader, conns, image_topic, set(position), progress):
            on_image(position[index], index, rgb, grey)
    finally:
        reader.close()
    start = datetime.datetime.fromtimestamp(origin / 1e9, tz=datetime.UTC)
    info = {
        "source": {
            "bag": str(bag.resolve()),
            "image_topic": image_topic,
            "cmd_topic": cmd_topic,
            "executed_topic": ex_topic,
            "topic_types": types,
            "typestore_if_no_definitions": opts["typestore"],
            "executed": "measured" if ex_topic is not None else "copied from commands",
            "commands": "executed speeds" if opts["segment_by"] == "executed" else "commanded",
        },
        "pairing": {
            k: opts[k]
            for k in (
                "interval_s",
                "settle_s",
                "time_tolerance_s",
                "cmd_tolerance_mm_s",
                "cmd_timeout_s",
                "segment_by",
                "add_zero_velocity",
            )
        },
        "speeds": {
            "w_eff_m": opts["speed"].w_eff,
            "wheel_units": opts["speed"].wheel_units,
            "wheel_radius_m": opts["speed"].wheel_radius_m,
            "left_joints": list(opts["speed"].left_joints),
            "right_joints": list(opts["speed"].right_joints),
        },
        "clock": clock,
        "start_time_ns": origin,
        "start_time_utc": start.isoformat(),
        "frame_times_s": plan.frame_times_s.tolist(),
        "frame_message_index": plan.frame_index.tolist(),
    }
    return plan, info
