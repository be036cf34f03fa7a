"""Reading a recording for ``import-bag``: type stores, streaming passes, speeds, images, clocks.

A bag is read twice, never held in memory: :func:`scan` reads every speed message and only the
*time stamps* of the images (the first image is decoded at once, so a wrong camera geometry or
encoding is refused before the rest is read); :func:`iter_images` then decodes just the frames
the pairing uses, one at a time. Message bytes that do not match their type become an
:class:`~anticipation.errors.ImportBagError` naming the topic and the message's index.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from anticipation.errors import ImportBagError

TWIST_TYPES = ("geometry_msgs/msg/Twist", "geometry_msgs/msg/TwistStamped")
WHEEL_TYPES = ("std_msgs/msg/Float32MultiArray", "std_msgs/msg/Float64MultiArray")
ODOM_TYPES = ("nav_msgs/msg/Odometry",)
JOINT_TYPES = ("sensor_msgs/msg/JointState",)
IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
CMD_TYPES = TWIST_TYPES + WHEEL_TYPES
EXECUTED_TYPES = TWIST_TYPES + WHEEL_TYPES + ODOM_TYPES + JOINT_TYPES
WHEEL_SCALE = {"mm/s": 1.0, "m/s": 1000.0}
TYPESTORES = (
    "ros1_noetic",
    "ros2_dashing",
    "ros2_eloquent",
    "ros2_foxy",
    "ros2_galactic",
    "ros2_humble",
    "ros2_iron",
    "ros2_jazzy",
    "ros2_kilted",
    "latest",
)
"""``rosbags.typesys.Stores`` values usable for bags without type definitions."""


def open_bag(bag: str | os.PathLike, typestore: str = "ros2_humble"):
    """Open a bag with ``rosbags``' ``AnyReader``; ``typestore`` serves bags without types.

    ROS 2 bags recorded by Humble and earlier (sqlite3, metadata version <= 5) carry no message
    definitions; their types come from ``typestore`` (a ``rosbags.typesys.Stores`` value).
    """
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.typesys import Stores, get_typestore

    bag = Path(bag)
    if typestore not in TYPESTORES:
        raise ImportBagError(f"'typestore' = {typestore!r}; allowed: {list(TYPESTORES)}")
    if not bag.exists():
        raise ImportBagError(f"{bag}: no such bag file or directory")
    try:
        reader = AnyReader([bag], default_typestore=get_typestore(Stores(typestore)))
        reader.open()
    except (AnyReaderError, OSError, ValueError) as exc:
        raise ImportBagError(f"{bag}: not a readable ROS 1 or ROS 2 bag ({exc})") from exc
    return reader


def check_topic(reader, bag, topic: str, kinds: tuple[str, ...]) -> str:
    """The message type of ``topic``; refuses a missing topic or another type."""
    topics = {c.topic: c.msgtype for c in reader.connections}
    if topic not in topics:
        raise ImportBagError(f"{bag}: topic {topic!r} not in the bag; it has {sorted(topics)}")
    if topics[topic] not in kinds:
        raise ImportBagError(
            f"{bag}: topic {topic!r} has type {topics[topic]}; expected one of {kinds}"
        )
    return topics[topic]


def image_connections(reader, bag, topic: str) -> list:
    """The connections of an image topic (checked)."""
    check_topic(reader, bag, topic, IMAGE_TYPES)
    return [c for c in reader.connections if c.topic == topic]


def deserialize(reader, raw: bytes, conn, index: int, ns: int):
    """``reader.deserialize`` whose failure names the topic and the message's index."""
    from rosbags.highlevel import AnyReaderError

    try:
        return reader.deserialize(raw, conn.msgtype)
    except (AnyReaderError, ValueError, IndexError, TypeError) as exc:
        raise ImportBagError(
            f"topic {conn.topic!r}, message {index} (0-based; received "
            f"{(ns - reader.start_time) / 1e9:.3f} s into the bag): its {len(raw)} bytes do not "
            f"match the type {conn.msgtype} ({exc}); check the bag, or the --typestore of a bag "
            "without type definitions"
        ) from exc


def header_ns(msg: Any) -> int:
    """The header stamp (ns), 0 for messages without header or with an unset stamp."""
    header = getattr(msg, "header", None)
    if header is None:
        return 0
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def decode(msg: Any, msgtype: str, topic: str) -> tuple[np.ndarray, bool]:
    """Decode an image message: ``(uint8 RGB (H, W, 3), grey)``; ``grey``: one channel only."""
    if msgtype.endswith("CompressedImage"):
        import imageio.v3 as iio

        try:
            img = np.asarray(iio.imread(bytes(msg.data)))
        except Exception as exc:  # imageio raises many kinds for corrupt data
            raise ImportBagError(
                f"topic {topic!r}: cannot decode a compressed image ({exc})"
            ) from exc
    else:
        enc = str(msg.encoding).lower()
        channels = {"rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4, "mono8": 1}
        if enc not in channels:
            raise ImportBagError(
                f"topic {topic!r}: field 'encoding' is {msg.encoding!r}; supported: "
                f"{sorted(channels)}"
            )
        h, w, c = int(msg.height), int(msg.width), channels[enc]
        buf = np.asarray(msg.data, dtype=np.uint8).reshape(-1)
        step = int(msg.step)
        if step < w * c or buf.size < h * step:
            raise ImportBagError(
                f"topic {topic!r}: image data of {buf.size} bytes does not fit "
                f"height={h}, step={step} for {w}x{c}"
            )
        img = buf[: h * step].reshape(h, step)[:, : w * c].reshape(h, w, c)
        if enc.startswith("bgr"):
            img = img[..., [2, 1, 0, *([3] if c == 4 else [])]]
    if img.ndim == 2:
        img = img[..., None]
    grey = img.shape[2] in (1, 2)  # mono, or mono with alpha
    if grey:
        img = np.repeat(img[..., :1], 3, axis=2)
    return np.ascontiguousarray(img[..., :3], dtype=np.uint8), grey


@dataclass(frozen=True)
class SpeedOptions:
    """How speed messages become wheel speeds ``(v_L, v_R)`` in mm/s.

    Attributes:
        w_eff: effective wheel separation for twists (m).
        wheel_units: units of a 2-value multi-array, ``"mm/s"`` or ``"m/s"``.
        wheel_radius_m: wheel radius for ``JointState`` velocities (rad/s) (m).
        left_joints, right_joints: ``JointState`` names per side (their velocities are averaged);
            empty: every joint whose name contains ``left`` / ``right``.
    """

    w_eff: float
    wheel_units: str = "mm/s"
    wheel_radius_m: float = 0.1075
    left_joints: tuple[str, ...] = ()
    right_joints: tuple[str, ...] = ()


def twist_to_wheels(linear_m_s: float, angular_rad_s: float, w_eff: float) -> np.ndarray:
    """Skid-steer wheel speeds (mm/s) ``v_L = v - ω w/2``, ``v_R = v + ω w/2`` of a twist."""
    half = 0.5 * w_eff * angular_rad_s
    return np.array([(linear_m_s - half) * 1000.0, (linear_m_s + half) * 1000.0])


def _joint_side(names: list[str], wanted: tuple[str, ...], side: str, topic: str) -> list[int]:
    if wanted:
        missing = [n for n in wanted if n not in names]
        if missing:
            raise ImportBagError(
                f"topic {topic!r}: joints {missing} not in the JointState names {names}"
            )
        return [names.index(n) for n in wanted]
    found = [i for i, n in enumerate(names) if side in n.lower()]
    if not found:
        raise ImportBagError(
            f"topic {topic!r}: no joint name contains {side!r} (names {names}); pass "
            f"--{side}-joints NAME[,NAME]"
        )
    return found


def speeds(msg: Any, msgtype: str, topic: str, index: int, opts: SpeedOptions) -> np.ndarray:
    """Wheel speeds ``(2,)`` (mm/s) of a Twist(Stamped), Odometry, JointState or multi-array."""
    if msgtype in TWIST_TYPES:
        twist = msg.twist if msgtype.endswith("TwistStamped") else msg
        return twist_to_wheels(float(twist.linear.x), float(twist.angular.z), opts.w_eff)
    if msgtype in ODOM_TYPES:
        tw = msg.twist.twist
        return twist_to_wheels(float(tw.linear.x), float(tw.angular.z), opts.w_eff)
    if msgtype in JOINT_TYPES:
        names = [str(n) for n in msg.name]
        vel = np.asarray(msg.velocity, dtype=np.float64).reshape(-1)
        if vel.size != len(names):
            raise ImportBagError(
                f"topic {topic!r}, message {index}: {vel.size} velocities for {len(names)} "
                "joint names (a JointState without wheel velocities?)"
            )
        left = _joint_side(names, opts.left_joints, "left", topic)
        right = _joint_side(names, opts.right_joints, "right", topic)
        scale = opts.wheel_radius_m * 1000.0
        return np.array([vel[left].mean() * scale, vel[right].mean() * scale])
    data = np.asarray(msg.data, dtype=np.float64).reshape(-1)
    if data.size != 2:
        raise ImportBagError(
            f"topic {topic!r}, message {index}: field 'data' has {data.size} values; expected 2 "
            "([v_L, v_R])"
        )
    return data * WHEEL_SCALE[opts.wheel_units]


@dataclass
class Stream:
    """The time stamps (and values) of one topic, in bag order.

    Attributes:
        receive_ns: int64 ``(M,)`` the recorder's receive times.
        header_ns: int64 ``(M,)`` header stamps, 0 where a message has none.
        values: float64 ``(M, 2)`` wheel speeds (mm/s); empty for images.
    """

    receive_ns: list[int] = field(default_factory=list)
    header_ns: list[int] = field(default_factory=list)
    values: list[np.ndarray] = field(default_factory=list)


def scan(
    reader,
    topics: dict[str, str],
    image_topic: str,
    opts: SpeedOptions,
    on_first_image: Callable[[np.ndarray, bool], None],
    progress: bool = False,
) -> dict[str, Stream]:
    """First pass: every speed message and each image's stamps; the first image is decoded.

    Args:
        reader: an open ``AnyReader``.
        topics: the topics to read (topic -> message type).
        image_topic: which of them is the camera.
        opts: speed conversion.
        on_first_image: called with ``(rgb, grey)`` of the first image, before the rest is read
            (it checks the camera geometry and encoding and may raise).
        progress: tqdm bar.

    Returns:
        topic -> :class:`Stream`.
    """
    from tqdm.auto import tqdm

    conns = [c for c in reader.connections if c.topic in topics]
    streams = {t: Stream() for t in topics}
    counts = dict.fromkeys(topics, 0)
    total = sum(c.msgcount for c in conns)
    msgs = reader.messages(connections=conns)
    for conn, ns, raw in tqdm(msgs, total=total, disable=not progress, desc="read bag"):
        topic = conn.topic
        index = counts[topic]
        counts[topic] += 1
        msg = deserialize(reader, raw, conn, index, ns)
        s = streams[topic]
        s.receive_ns.append(int(ns))
        s.header_ns.append(header_ns(msg))
        if topic == image_topic:
            if index == 0:
                on_first_image(*decode(msg, conn.msgtype, topic))
        else:
            s.values.append(speeds(msg, conn.msgtype, topic, index, opts))
        del msg, raw
    return streams


def iter_images(
    reader, conns: list, topic: str, wanted: set[int], progress: bool = False
) -> Iterator[tuple[int, np.ndarray, bool]]:
    """Second pass: ``(index, rgb, grey)`` of the images with message index in ``wanted``.

    Images are decoded one at a time and the pass stops after the last wanted one.
    """
    from tqdm.auto import tqdm

    if not wanted:
        return
    last = max(wanted)
    bar = tqdm(total=len(wanted), disable=not progress, desc="sense")
    try:
        for index, (conn, ns, raw) in enumerate(reader.messages(connections=conns)):
            if index in wanted:
                msg = deserialize(reader, raw, conn, index, ns)
                rgb, grey = decode(msg, conn.msgtype, topic)
                del msg
                bar.update()
                yield index, rgb, grey
            if index >= last:
                break
    finally:
        bar.close()
