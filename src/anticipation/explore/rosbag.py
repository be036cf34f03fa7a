"""Import a real robot's recording (ROS 1 ``.bag`` or ROS 2 bag directory) as a dataset.

A user with a real omnidirectional robot records the camera and the commanded wheel speeds while
the robot explores (ideally as in P1 §3.1 / P2 §2.2: constant-velocity sequences); this module
turns the recording into the same :class:`~anticipation.explore.dataset.Dataset` the simulated
protocols write, so that the forward models train on it unchanged. Bags are read with the
pure-Python ``rosbags`` library (no ROS installation needed).

Pairing (the protocol's 2 s intervals):

1. The command stream becomes a step function. Each run of equal commands (within
   ``cmd_tolerance_mm_s``) is one *sequence* ``[s, e)``; a new command message that differs starts
   a new sequence.
2. Inside a sequence, frames are sampled at ``s + settle_s + k * interval_s`` (``k = 0, 1, ...``)
   for as long as the sample time is ``<= e + time_tolerance_s``; the frame nearest each sample
   time is used if it lies within ``time_tolerance_s``, else the sequence stops there.
   ``settle_s`` defaults to one interval: as in P1 §3.1, no image is taken at the start of a
   sequence, so the first (acceleration) interval never forms a pattern. ``settle_s = 1.0``
   mimics P2 §2.2's one-second acceleration phase; ``settle_s = 0`` with commands that change at
   image times suits P2 §2.3's random walks.
3. Consecutive samples form one pattern with the sequence's command. Optionally (P1 §3.1) a
   zero-velocity pattern is added from each sequence's first frame.

Commands come from ``geometry_msgs/Twist`` or ``TwistStamped`` (``v_L = v - ω W/2``,
``v_R = v + ω W/2`` with the effective skid-steer separation ``W = W_EFF = 0.588 m``, m/s →
mm/s) or from a wheel-speed topic (``std_msgs/Float32MultiArray`` / ``Float64MultiArray`` holding
``[v_L, v_R]``, in ``wheel_units``). Measured speeds (``executed``) come from an optional topic of
the same kinds (e.g. odometry twist republished, or the wheel encoders); without one they are a
copy of the commands, which the metadata states.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from anticipation.errors import ImportBagError
from anticipation.explore.dataset import Dataset, new_metadata, save_dataset

W_EFF = 0.588
"""Effective skid-steer wheel separation of the Pioneer 2-AT (m); see papers/README.md."""
INTERVAL_S = 2.0
"""The protocols' interval between two images (s), P1 §3.1, P2 §2.2."""

TWIST_TYPES = ("geometry_msgs/msg/Twist", "geometry_msgs/msg/TwistStamped")
WHEEL_TYPES = ("std_msgs/msg/Float32MultiArray", "std_msgs/msg/Float64MultiArray")
IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
_WHEEL_SCALE = {"mm/s": 1.0, "m/s": 1000.0}


def twist_to_wheels(linear_m_s: float, angular_rad_s: float, w_eff: float = W_EFF) -> np.ndarray:
    """Convert a body twist to skid-steer wheel speeds.

    Args:
        linear_m_s: forward speed ``v`` (m/s).
        angular_rad_s: yaw rate ``ω`` (rad/s, counter-clockwise positive).
        w_eff: effective wheel separation (m).

    Returns:
        float ``(2,)``: ``(v_L, v_R)`` in mm/s, ``v_L = v - ω w/2``, ``v_R = v + ω w/2``.
    """
    half = 0.5 * w_eff * angular_rad_s
    return np.array([(linear_m_s - half) * 1000.0, (linear_m_s + half) * 1000.0])


def _stamp_ns(msg: Any, bag_ns: int) -> int:
    header = getattr(msg, "header", None)
    if header is not None:
        ns = int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)
        if ns > 0:
            return ns
    return int(bag_ns)


def _speeds(msg: Any, msgtype: str, topic: str, units: str, w_eff: float) -> np.ndarray:
    if msgtype in TWIST_TYPES:
        twist = msg.twist if msgtype.endswith("TwistStamped") else msg
        return twist_to_wheels(float(twist.linear.x), float(twist.angular.z), w_eff)
    data = np.asarray(msg.data, dtype=np.float64).reshape(-1)
    if data.size != 2:
        raise ImportBagError(
            f"topic {topic!r}: field 'data' has {data.size} values; expected 2 ([v_L, v_R])"
        )
    return data * _WHEEL_SCALE[units]


def decode_image(msg: Any, msgtype: str, topic: str) -> np.ndarray:
    """Decode a ``sensor_msgs/Image`` or ``CompressedImage`` to uint8 RGB ``(H, W, 3)``.

    Raw images may be ``rgb8``, ``bgr8``, ``rgba8``, ``bgra8`` or ``mono8``; compressed ones any
    format ``imageio`` reads (JPEG, PNG).
    """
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
        buf = np.frombuffer(bytes(msg.data), dtype=np.uint8)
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
    if img.shape[2] == 1:
        img = np.repeat(img, 3, axis=2)
    return np.ascontiguousarray(img[..., :3], dtype=np.uint8)


@dataclass
class BagPairs:
    """Frames and patterns found in a recording, before sensing.

    Attributes:
        frame_times_s: float64 ``(F,)`` time of each selected frame, seconds from bag start.
        images: uint8 ``(F, H, W, 3)`` the selected camera frames.
        src, dst: int64 ``(N,)`` frame indices of each pattern.
        commands, executed: float32 ``(N, 2)`` wheel speeds in mm/s.
        sequence, step: int64 ``(N,)`` as in :class:`~anticipation.explore.dataset.Dataset`.
    """

    frame_times_s: np.ndarray
    images: np.ndarray
    src: np.ndarray
    dst: np.ndarray
    commands: np.ndarray
    executed: np.ndarray
    sequence: np.ndarray
    step: np.ndarray


def _segments(times: np.ndarray, values: np.ndarray, tol: float, end: float) -> list[tuple]:
    """Runs of equal commands: list of ``(start_s, end_s, command (2,))``."""
    segs: list[tuple] = []
    for t, v in zip(times, values, strict=True):
        if segs and np.all(np.abs(v - segs[-1][2]) <= tol):
            continue
        if segs:
            segs[-1] = (segs[-1][0], float(t), segs[-1][2])
        segs.append((float(t), end, v))
    return segs


def _lookup(times: np.ndarray, values: np.ndarray, t0: float, t1: float) -> np.ndarray | None:
    """Mean of the measured speeds with time stamps in ``[t0, t1)`` (None when there are none)."""
    sel = (times >= t0) & (times < t1)
    return values[sel].mean(axis=0) if np.any(sel) else None


def read_bag_pairs(
    bag: str | os.PathLike,
    image_topic: str,
    cmd_topic: str,
    *,
    executed_topic: str | None = None,
    interval_s: float = INTERVAL_S,
    settle_s: float | None = None,
    time_tolerance_s: float = 0.1,
    cmd_tolerance_mm_s: float = 1.0,
    wheel_units: str = "mm/s",
    w_eff: float = W_EFF,
    add_zero_velocity: bool = False,
    progress: bool = False,
) -> BagPairs:
    """Read a bag and pair frames with commands at the protocol's intervals (module docstring).

    Args:
        bag: a ROS 1 ``.bag`` file or a ROS 2 bag directory.
        image_topic: the camera topic (``sensor_msgs/Image`` or ``CompressedImage``).
        cmd_topic: the commanded speeds (``Twist``, ``TwistStamped`` or a 2-value multi-array).
        executed_topic: optional measured wheel speeds (same message kinds as ``cmd_topic``).
        interval_s: time between the two frames of a pattern (s), default 2.0 (P1 §3.1).
        settle_s: time from a command change to the first frame of its sequence (s); default
            ``interval_s`` (the first interval is discarded, P1 §3.1).
        time_tolerance_s: largest allowed offset of a frame from its sample time (s).
        cmd_tolerance_mm_s: commands closer than this (per wheel, mm/s) count as unchanged.
        wheel_units: ``"mm/s"`` or ``"m/s"`` for multi-array wheel-speed topics.
        w_eff: wheel separation for Twist conversion (m).
        add_zero_velocity: add ``(first frame, (0, 0), first frame)`` per sequence (P1 §3.1).
        progress: show a tqdm bar over the bag's messages.

    Returns:
        :class:`BagPairs`.

    Raises:
        ImportBagError: unreadable bag, a missing topic, an unsupported message type or encoding,
            bad parameters, or no pattern found.
    """
    from rosbags.highlevel import AnyReader, AnyReaderError

    bag = Path(bag)
    if wheel_units not in _WHEEL_SCALE:
        raise ImportBagError(
            f"'wheel_units' must be one of {sorted(_WHEEL_SCALE)}; got {wheel_units!r}"
        )
    if not interval_s > 0:
        raise ImportBagError(f"'interval_s' must be > 0 s; got {interval_s!r}")
    settle = interval_s if settle_s is None else float(settle_s)
    if settle < 0 or time_tolerance_s < 0 or time_tolerance_s >= interval_s / 2:
        raise ImportBagError(
            f"'settle_s' must be >= 0 and 'time_tolerance_s' in [0, interval_s/2); got "
            f"{settle!r}, {time_tolerance_s!r}"
        )
    if not bag.exists():
        raise ImportBagError(f"{bag}: no such bag file or directory")
    try:
        reader = AnyReader([bag])
        reader.open()
    except (AnyReaderError, OSError, ValueError) as exc:
        raise ImportBagError(f"{bag}: not a readable ROS 1 or ROS 2 bag ({exc})") from exc
    try:
        topics = {c.topic: c.msgtype for c in reader.connections}
        checks = [(image_topic, IMAGE_TYPES), (cmd_topic, TWIST_TYPES + WHEEL_TYPES)]
        if executed_topic is not None:
            checks.append((executed_topic, TWIST_TYPES + WHEEL_TYPES))
        wanted = dict(checks)
        for topic, kinds in checks:
            if topic not in topics:
                raise ImportBagError(
                    f"{bag}: topic {topic!r} not in the bag; it has {sorted(topics)}"
                )
            if topics[topic] not in kinds:
                raise ImportBagError(
                    f"{bag}: topic {topic!r} has type {topics[topic]}; expected one of {kinds}"
                )
        conns = [c for c in reader.connections if c.topic in wanted]
        t_origin = reader.start_time
        img_t: list[int] = []
        img_raw: list[tuple[bytes, str]] = []
        streams: dict[str, tuple[list[int], list[np.ndarray]]] = {
            t: ([], []) for t in wanted if t != image_topic
        }
        total = sum(c.msgcount for c in conns)
        msgs = reader.messages(connections=conns)
        for conn, ns, raw in tqdm(msgs, total=total, disable=not progress, desc="read bag"):
            if conn.topic == image_topic:
                msg = reader.deserialize(raw, conn.msgtype)
                img_t.append(_stamp_ns(msg, ns))
                img_raw.append((raw, conn.msgtype))
            else:
                msg = reader.deserialize(raw, conn.msgtype)
                tl, vl = streams[conn.topic]
                tl.append(_stamp_ns(msg, ns))
                vl.append(_speeds(msg, conn.msgtype, conn.topic, wheel_units, w_eff))
        end_s = (reader.end_time - t_origin) / 1e9

        def to_s(ns_list: list[int]) -> np.ndarray:
            return (np.asarray(ns_list, dtype=np.int64) - t_origin) / 1e9

        if not img_t:
            raise ImportBagError(f"{bag}: topic {image_topic!r} has no messages")
        if not streams[cmd_topic][0]:
            raise ImportBagError(f"{bag}: topic {cmd_topic!r} has no messages")
        order = np.argsort(to_s(img_t), kind="stable")
        frame_t = to_s(img_t)[order]
        raw_sorted = [img_raw[i] for i in order]
        cmd_t = to_s(streams[cmd_topic][0])
        cmd_v = np.asarray(streams[cmd_topic][1])
        o = np.argsort(cmd_t, kind="stable")
        segs = _segments(cmd_t[o], cmd_v[o], cmd_tolerance_mm_s, max(end_s, frame_t[-1]))
        if executed_topic is not None:
            ex_t = to_s(streams[executed_topic][0])
            ex_v = np.asarray(streams[executed_topic][1]).reshape(-1, 2)

        chosen: dict[int, int] = {}  # bag frame index -> dataset frame index
        rows: list[tuple] = []

        def frame_at(t: float) -> int | None:
            j = int(np.searchsorted(frame_t, t))
            cands = [i for i in (j - 1, j) if 0 <= i < frame_t.size]
            if not cands:
                return None
            best = min(cands, key=lambda i: abs(frame_t[i] - t))
            if abs(frame_t[best] - t) > time_tolerance_s:
                return None
            return chosen.setdefault(best, len(chosen))

        for seq_id, (s, e, cmd) in enumerate(segs):
            prev = frame_at(s + settle)
            if prev is None or s + settle > e + time_tolerance_s:
                continue
            if add_zero_velocity:
                rows.append((prev, prev, np.zeros(2), np.zeros(2), seq_id, 0))
            k = 1
            while (t1 := s + settle + k * interval_s) <= e + time_tolerance_s:
                nxt = frame_at(t1)
                if nxt is None:
                    break
                measured = cmd
                if executed_topic is not None:
                    measured = _lookup(ex_t, ex_v, t1 - interval_s, min(t1, e))
                    if measured is None:
                        measured = np.full(2, np.nan)
                step = int(round((t1 - interval_s - s) / interval_s)) + 1
                rows.append((prev, nxt, cmd, measured, seq_id, step))
                prev, k = nxt, k + 1
        rows = [r for r in rows if np.all(np.isfinite(r[3]))]
        if not any(r[0] != r[1] for r in rows):
            raise ImportBagError(
                f"{bag}: no pair of frames {interval_s:g} s apart under one constant command "
                f"(settle_s={settle:g}, time_tolerance_s={time_tolerance_s:g}); check the topics, "
                "the interval, and that the recording holds each command for a while"
            )
        used_frames = sorted(chosen, key=chosen.get)
        decoded = []
        for i in used_frames:
            raw, msgtype = raw_sorted[i]
            decoded.append(decode_image(reader.deserialize(raw, msgtype), msgtype, image_topic))
        shapes = {im.shape for im in decoded}
        if len(shapes) != 1:
            raise ImportBagError(
                f"{bag}: topic {image_topic!r} changes its image size within the recording "
                f"({sorted(shapes)}); split the bag where the camera settings change"
            )
        images = np.stack(decoded)
    finally:
        reader.close()
    arr = np.asarray
    return BagPairs(
        frame_times_s=frame_t[used_frames].astype(np.float64),
        images=images,
        src=arr([r[0] for r in rows], dtype=np.int64),
        dst=arr([r[1] for r in rows], dtype=np.int64),
        commands=arr([r[2] for r in rows], dtype=np.float32).reshape(-1, 2),
        executed=arr([r[3] for r in rows], dtype=np.float32).reshape(-1, 2),
        sequence=arr([r[4] for r in rows], dtype=np.int64),
        step=arr([r[5] for r in rows], dtype=np.int64),
    )


def import_bag(
    bag: str | os.PathLike,
    image_topic: str,
    cmd_topic: str,
    out_path: str | os.PathLike,
    *,
    kind: str = "retina",
    sensor: Callable[[np.ndarray], np.ndarray] | None = None,
    keep_rgb: bool = False,
    progress: bool = True,
    **pairing: Any,
) -> Path:
    """Import a bag as a dataset file (``anticipation import-bag``).

    Args:
        bag: ROS 1 ``.bag`` file or ROS 2 bag directory.
        image_topic: camera topic.
        cmd_topic: commanded-speed topic.
        out_path: dataset file to write (HDF5, atomically).
        kind: ``"retina"`` (P1 40x40 images via :class:`anticipation.sensing.retina.Retina`) or
            ``"sectors"`` (P2 10 sector distances via
            :func:`anticipation.sensing.sectors.p2_sensor`, the simulated P2 camera's geometry:
            pass ``sensor`` for a real camera).
        sensor: a callable ``rgb (H, W, 3) uint8 -> frame`` replacing the default sensing, e.g.
            a ``Retina`` configured for the user's camera (image centre, mirror radius).
        keep_rgb: store the raw camera frames too.
        progress: show progress bars.
        **pairing: keyword arguments of :func:`read_bag_pairs` (``executed_topic``,
            ``interval_s``, ``settle_s``, ``time_tolerance_s``, ``cmd_tolerance_mm_s``,
            ``wheel_units``, ``w_eff``, ``add_zero_velocity``).

    Returns:
        ``out_path``.
    """
    if kind not in ("retina", "sectors"):
        raise ImportBagError(f"'kind' must be 'retina' or 'sectors'; got {kind!r}")
    pairs = read_bag_pairs(bag, image_topic, cmd_topic, progress=progress, **pairing)
    if sensor is None:
        if kind == "retina":
            from anticipation.sensing.retina import Retina

            sensor = Retina().process
        else:
            from anticipation.sensing.sectors import p2_sensor

            sensor = p2_sensor().process  # the simulated P2 camera's geometry
    frames = np.stack(
        [
            np.asarray(sensor(im), dtype=np.float32)
            for im in tqdm(pairs.images, disable=not progress, desc="sense")
        ]
    )
    has_executed = pairing.get("executed_topic") is not None
    meta = new_metadata(
        "import-bag",
        None,
        source={
            "bag": str(Path(bag).resolve()),
            "image_topic": image_topic,
            "cmd_topic": cmd_topic,
            "executed": "measured" if has_executed else "copied from commands",
        },
        pairing={k: v for k, v in pairing.items()},
        kind=kind,
        image_size=list(pairs.images.shape[1:3]),
        frame_times_s=pairs.frame_times_s.tolist(),
        sensor=getattr(sensor, "__qualname__", type(sensor).__name__),
    )
    ds = Dataset(
        frames=frames,
        frame_pose=np.full((frames.shape[0], 3), np.nan),
        src=pairs.src,
        dst=pairs.dst,
        commands=pairs.commands,
        executed=pairs.executed,
        sequence=pairs.sequence,
        step=pairs.step,
        metadata=meta,
        rgb=pairs.images if keep_rgb else None,
    )
    return save_dataset(ds, out_path)
