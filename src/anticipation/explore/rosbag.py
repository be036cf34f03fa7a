"""Import a real robot's recording (ROS 1 ``.bag`` or ROS 2 bag directory) as a dataset.

A user with a real omnidirectional robot records the camera and the commanded wheel speeds while
the robot explores (ideally as in P1 §3.1 / P2 §2.2: constant-velocity sequences); this module
turns the recording into the same :class:`~anticipation.explore.dataset.Dataset` the simulated
protocols write, so that the forward models train on it unchanged. Bags are read with the
pure-Python ``rosbags`` library (no ROS installation needed), streamed in two passes
(:mod:`~anticipation.explore._bag_read`): memory holds a few images plus the output, whatever the
recording's length. ``docs/real-robot.md`` walks through an import step by step.

Pairing (the protocol's 2 s intervals; :mod:`~anticipation.explore._bag_pairing`):

1. All topics are put on one clock (header stamps if they agree with the bag's receive times,
   else receive times, said in a warning; ``stamps`` chooses).
2. The command stream (or, with ``segment_by="executed"``, the measured speeds) becomes a step
   function cut into *sequences* ``[s, e)``: a sequence ends where the speeds leave its first
   value by more than ``cmd_tolerance_mm_s`` (per wheel), or ``cmd_timeout_s`` after its last
   message when the next one is late (a driver's watchdog stops the robot then).
3. Inside a sequence, frames are sampled at ``s + settle_s + k * interval_s`` (``k = 0, 1, ...``)
   for as long as the sample time is ``<= e + time_tolerance_s``; the frame nearest each sample
   time is used if it lies within ``time_tolerance_s``, else the sequence stops there.
   ``settle_s`` defaults to one interval: as in P1 §3.1, no image is taken at the start of a
   sequence, so the first (acceleration) interval never forms a pattern. ``settle_s = 1.0``
   mimics P2 §2.2's one-second acceleration phase; ``settle_s = 0`` with commands that change at
   image times suits P2 §2.3's random walks.
4. Consecutive samples form one pattern; its command is the time-weighted mean of the step
   function over the interval (the command itself when it is constant). Optionally (P1 §3.1) a
   zero-velocity pattern is added from each sequence's first frame. Only frames that patterns
   use are sensed and stored.

Commands come from ``geometry_msgs/Twist`` or ``TwistStamped`` (``v_L = v - ω W/2``,
``v_R = v + ω W/2`` with the effective skid-steer separation ``W = w_eff``, default the
Pioneer's :data:`W_EFF` = 0.588 m; m/s → mm/s) or from a wheel-speed topic
(``std_msgs/Float32MultiArray`` / ``Float64MultiArray`` holding ``[v_L, v_R]``, in
``wheel_units``). Measured speeds (``executed``) come from an optional topic of those kinds, a
``nav_msgs/Odometry`` (its twist) or a wheel ``sensor_msgs/JointState`` (velocities in rad/s times
``wheel_radius_m``, averaged per side); without one they are a copy of the commands, which the
metadata states.

Sensing needs the camera geometry (:class:`~anticipation.explore.rosbag_geometry.CameraGeometry`:
image centre, mirror radius, robot centre, radial range), checked against the first image before
the rest is read; 240 x 240 frames without one are taken as the simulator's camera's.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from anticipation.errors import ImportBagError
from anticipation.explore import _bag_import as I
from anticipation.explore import _bag_pairing as P
from anticipation.explore import _bag_read as R
from anticipation.explore._bag_import import CMD_TIMEOUT_S, INTERVAL_S, W_EFF, WHEEL_RADIUS_M
from anticipation.explore._bag_read import IMAGE_TYPES, TWIST_TYPES, WHEEL_TYPES
from anticipation.explore.dataset import Dataset, new_metadata, save_dataset
from anticipation.explore.rosbag_geometry import SIM_IMAGE_SIZE, CameraGeometry, simulated_geometry

__all__ = [
    "W_EFF",
    "INTERVAL_S",
    "CMD_TIMEOUT_S",
    "WHEEL_RADIUS_M",
    "DARK_LEVEL",
    "CameraGeometry",
    "BagPairs",
    "twist_to_wheels",
    "decode_image",
    "read_bag_pairs",
    "import_bag",
    "IMAGE_TYPES",
    "TWIST_TYPES",
    "WHEEL_TYPES",
]

DARK_LEVEL = 80.0
"""Default grey level below which ``obstacle="dark"`` sees an obstacle (0-255)."""


def twist_to_wheels(linear_m_s: float, angular_rad_s: float, w_eff: float = W_EFF) -> np.ndarray:
    """Convert a body twist to skid-steer wheel speeds.

    Args:
        linear_m_s: forward speed ``v`` (m/s).
        angular_rad_s: yaw rate ``ω`` (rad/s, counter-clockwise positive).
        w_eff: effective wheel separation (m).

    Returns:
        float ``(2,)``: ``(v_L, v_R)`` in mm/s, ``v_L = v - ω w/2``, ``v_R = v + ω w/2``.
    """
    return R.twist_to_wheels(linear_m_s, angular_rad_s, w_eff)


def decode_image(msg: Any, msgtype: str, topic: str) -> np.ndarray:
    """Decode a ``sensor_msgs/Image`` or ``CompressedImage`` to uint8 RGB ``(H, W, 3)``.

    Raw images may be ``rgb8``, ``bgr8``, ``rgba8``, ``bgra8`` or ``mono8`` (repeated to three
    channels); compressed ones any format ``imageio`` reads (JPEG, PNG).
    """
    return R.decode(msg, msgtype, topic)[0]


@dataclass
class BagPairs:
    """Frames and patterns found in a recording, before sensing.

    Attributes:
        frame_times_s: float64 ``(F,)`` time of each used frame, seconds from the origin.
        images: uint8 ``(F, H, W, 3)`` the used camera frames (only those).
        src, dst: int64 ``(N,)`` frame indices of each pattern.
        commands, executed: float32 ``(N, 2)`` wheel speeds in mm/s.
        sequence, step: int64 ``(N,)`` as in :class:`~anticipation.explore.dataset.Dataset`.
        info: JSON-ready description of the import (topics, clock, options, start time).
    """

    frame_times_s: np.ndarray
    images: np.ndarray
    src: np.ndarray
    dst: np.ndarray
    commands: np.ndarray
    executed: np.ndarray
    sequence: np.ndarray
    step: np.ndarray
    info: dict


def read_bag_pairs(
    bag: str | os.PathLike,
    image_topic: str,
    cmd_topic: str,
    *,
    progress: bool = False,
    **pairing: Any,
) -> BagPairs:
    """Read a bag and pair frames with commands at the protocol's intervals (module docstring).

    Args:
        bag: a ROS 1 ``.bag`` file or a ROS 2 bag directory.
        image_topic: the camera topic (``sensor_msgs/Image`` or ``CompressedImage``).
        cmd_topic: the commanded speeds (``Twist``, ``TwistStamped`` or a 2-value multi-array).
        progress: show tqdm bars over the bag's messages.
        **pairing: keyword options:

            * ``executed_topic``: measured speeds (the command kinds, ``Odometry`` or
              ``JointState``); default none (executed = commands).
            * ``interval_s``: time between the two frames of a pattern (s), default 2.0.
            * ``settle_s``: from a sequence's start to its first frame (s); default
              ``interval_s`` (the first interval is discarded, P1 §3.1).
            * ``time_tolerance_s``: largest offset of a frame from its sample time, and of the
              topics' clocks from each other (s), default 0.1.
            * ``cmd_tolerance_mm_s``: speeds within this of a sequence's first value (per wheel,
              mm/s) continue it, default 1.
            * ``cmd_timeout_s``: a sequence ends this long after its last message when the next
              is late (s), default :data:`CMD_TIMEOUT_S`; ``0`` or ``None`` holds commands.
            * ``segment_by``: ``"command"`` (default) or ``"executed"`` (sequences and pattern
              speeds from the measured speeds).
            * ``stamps``: ``"auto"`` (default), ``"header"`` or ``"receive"``
              (:func:`~anticipation.explore._bag_pairing.choose_clock`).
            * ``typestore``: ``rosbags`` store for bags without type definitions, default
              ``"ros2_humble"``.
            * ``wheel_units`` (``"mm/s"`` or ``"m/s"``), ``w_eff`` (m, default
              :data:`W_EFF`), ``wheel_radius_m`` (default :data:`WHEEL_RADIUS_M`),
              ``left_joints``/``right_joints`` (JointState names).
            * ``add_zero_velocity``: add ``(first frame, (0, 0), first frame)`` per sequence.

    Returns:
        :class:`BagPairs` (only the frames patterns use).

    Raises:
        ImportBagError: unreadable bag or message, a missing topic, an unsupported message type
            or encoding, clocks that disagree (``stamps="header"``), bad parameters, or no
            pattern found.
    """
    opts = I.options(**pairing)
    shape: list[tuple] = []
    images: list[np.ndarray | None] = []

    def first(rgb: np.ndarray, grey: bool) -> None:
        shape.append(rgb.shape)

    def keep(pos: int, index: int, rgb: np.ndarray, grey: bool) -> None:
        _same_shape(rgb, shape[0], image_topic, index)
        images.extend([None] * (pos + 1 - len(images)))
        images[pos] = rgb

    plan, info = I.read(bag, image_topic, cmd_topic, opts, first, keep, progress)
    return BagPairs(
        frame_times_s=plan.frame_times_s,
        images=np.stack(images),
        src=plan.src,
        dst=plan.dst,
        commands=plan.commands,
        executed=plan.executed,
        sequence=plan.sequence,
        step=plan.step,
        info=info,
    )


def _same_shape(rgb: np.ndarray, first: tuple, topic: str, index: int) -> None:
    if rgb.shape != first:
        raise ImportBagError(
            f"topic {topic!r} changes its image size within the recording (message 0: "
            f"{first}, message {index}: {rgb.shape}); split the bag where the camera settings "
            "change"
        )


def _dark_as_red(rgb: np.ndarray, level: float, disc: np.ndarray | None) -> np.ndarray:
    """A grey-level obstacle measure in the red channel: ``255 (level - grey) / level``, clipped.

    P1's retina and P2's sectors measure redness (``R - (G + B) / 2``); a grey camera has none.
    With ``obstacle="dark"`` a pixel's obstacle measure is its darkness below ``level`` instead:
    black reads 255, ``level`` and brighter read 0. Outside the mirror's ``disc`` (bool
    ``(H, W)``) it reads 0: the dark housing around the mirror is no obstacle.
    """
    grey = rgb.astype(np.float32).mean(axis=2)
    out = np.zeros(rgb.shape, np.uint8)
    red = np.clip(255.0 * (level - grey) / level, 0.0, 255.0).astype(np.uint8)
    out[..., 0] = red if disc is None else np.where(disc, red, 0)
    return out


def import_bag(
    bag: str | os.PathLike,
    image_topic: str,
    cmd_topic: str,
    out_path: str | os.PathLike,
    *,
    kind: str = "retina",
    geometry: CameraGeometry | None = None,
    sensor: Callable[[np.ndarray], np.ndarray] | None = None,
    obstacle: str = "red",
    dark_level: float = DARK_LEVEL,
    keep_rgb: bool = False,
    progress: bool = True,
    **pairing: Any,
) -> Path:
    """Import a bag as a dataset file (``anticipation import-bag``), streaming it.

    Args:
        bag: ROS 1 ``.bag`` file or ROS 2 bag directory.
        image_topic: camera topic.
        cmd_topic: commanded-speed topic.
        out_path: dataset file to write (HDF5, atomically).
        kind: ``"retina"`` (P1 40x40 images, :class:`~anticipation.sensing.retina.Retina`) or
            ``"sectors"`` (P2 10 sector distances,
            :class:`~anticipation.sensing.sectors.SectorSensor`).
        geometry: the camera geometry; ``None``: 240 x 240 frames are the simulator's camera's,
            other sizes are refused (before the rest of the bag is read).
        sensor: a callable ``rgb (H, W, 3) uint8 -> frame`` replacing the sensing built from
            ``geometry`` (then frames of any size are accepted, and no encoding is refused).
        obstacle: ``"red"`` (the papers' red bricks; grey ``mono8`` cameras are refused) or
            ``"dark"`` (pixels darker than ``dark_level`` are obstacles, :func:`_dark_as_red`).
        dark_level: grey level (0-255) of ``obstacle="dark"``, default :data:`DARK_LEVEL`.
        keep_rgb: store the used camera frames too.
        progress: show progress bars.
        **pairing: keyword options of :func:`read_bag_pairs`.

    Returns:
        ``out_path``.

    Warns:
        UserWarning: no frame shows any obstacle (a grey camera read for redness, the wrong
            obstacle measure or threshold), or the topics' clocks disagree (``stamps="auto"``).
    """
    if kind not in ("retina", "sectors"):
        raise ImportBagError(f"'kind' = {kind!r}; allowed: 'retina' or 'sectors'")
    if obstacle not in ("red", "dark"):
        raise ImportBagError(f"'obstacle' = {obstacle!r}; allowed: 'red' or 'dark'")
    if not 1 <= dark_level <= 255:
        raise ImportBagError(f"'dark_level' = {dark_level!r}; allowed: a number in [1, 255]")
    opts = I.options(**pairing)
    state: dict[str, Any] = {"seen": 0, "sensed": 0}

    def first(rgb: np.ndarray, grey: bool) -> None:
        state["shape"] = rgb.shape
        where = f"{Path(bag)}: topic {image_topic!r}"
        if sensor is not None:
            if geometry is not None:
                geometry.check(rgb.shape, where)
            state["sense"], state["geometry"] = sensor, geometry
            return
        if grey and obstacle == "red":
            raise ImportBagError(
                f"{where}: the camera is grey (one channel), but the sensing measures redness "
                "(P1 §3.2, P2 §2.4: red bricks), which would read every frame as empty; pass "
                "--obstacle dark to take dark pixels as obstacles"
            )
        geo = geometry
        if geo is None:
            if rgb.shape[:2] != SIM_IMAGE_SIZE:
                raise ImportBagError(
                    f"{where}: the first image is {rgb.shape[0]} x {rgb.shape[1]} (height x "
                    "width), not the simulated camera's 240 x 240, and no camera geometry was "
                    "given: pass --camera FILE or --center U,V --mirror-radius R (`anticipation "
                    "calibrate-mirror BAG --image-topic T` estimates them; docs/real-robot.md)"
                )
            geo, built = simulated_geometry(kind)
        else:
            geo.check(rgb.shape, where)
            built = geo.sensor(kind, rgb.shape[:2])
        state["geometry"], state["sensor"] = geo, built
        state["sense"] = built.process
        state["disc"] = geo.disc(rgb.shape[:2]) if obstacle == "dark" else None

    def sense(pos: int, index: int, rgb: np.ndarray, grey: bool) -> None:
        _same_shape(rgb, state["shape"], image_topic, index)
        dark = obstacle == "dark" and sensor is None
        img = _dark_as_red(rgb, dark_level, state["disc"]) if dark else rgb
        frame = np.asarray(state["sense"](img), dtype=np.float32)
        if "frames" not in state:
            n = state["n_frames"]
            state["frames"] = np.empty((n, *frame.shape), np.float32)
            if keep_rgb:
                state["rgb"] = np.empty((n, *rgb.shape), np.uint8)
        state["frames"][pos] = frame
        if keep_rgb:
            state["rgb"][pos] = rgb
        built = state.get("sensor")
        if built is not None and not state["seen"]:  # until the first obstacle is seen
            if kind == "sectors":  # any obstacle pixel the mirror sees
                hit = (built.obstacle_mask(img) & (built.sector_of_pixel >= 0)).any()
            else:
                hit = frame.max() >= 0.5
            state["seen"] += bool(hit)
            state["sensed"] += 1

    def planned(plan: P.Plan) -> None:
        state["n_frames"] = int(plan.frame_index.size)

    plan, info = I.read(bag, image_topic, cmd_topic, opts, first, sense, progress, planned)
    if state["sensed"] and not state["seen"]:
        warnings.warn(
            f"{bag}: topic {image_topic!r}: every one of the {state['sensed']} frames is empty "
            f"(no obstacle pixel; obstacle measure {obstacle!r}): check the camera (a grey or "
            "colour-less image has no red), --obstacle, --dark-level and the camera geometry",
            UserWarning,
            stacklevel=2,
        )
    geo = state.get("geometry")
    name = getattr(sensor, "__qualname__", type(sensor).__name__) if sensor else None
    meta = new_metadata(
        "import-bag",
        None,
        **info,
        kind=kind,
        camera_geometry=None if geo is None else geo.to_dict(),
        obstacle={"measure": obstacle, "dark_level": dark_level if obstacle == "dark" else None},
        image_size=list(state["shape"][:2]),
        sensor=name or type(state["sensor"]).__name__,
    )
    frames = state["frames"]
    ds = Dataset(
        frames=frames,
        frame_pose=np.full((frames.shape[0], 3), np.nan),
        src=plan.src,
        dst=plan.dst,
        commands=plan.commands,
        executed=plan.executed,
        sequence=plan.sequence,
        step=plan.step,
        metadata=meta,
        rgb=state.get("rgb"),
    )
    return save_dataset(ds, out_path)
