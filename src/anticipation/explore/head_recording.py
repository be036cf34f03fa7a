"""Recording P3's training sequences in the head world (P3 §II-C.1, §II-C.2, Fig. 3).

Two recordings train P3's two CTRNNs:

* :func:`record_self_motion`: the five basic self-motion sequences *idle, left, right, down,
  up* (contexts 0–4 in this order, P3 Fig. 3). The cup stands still, centred in the image with
  the head in its home position; each sequence starts at home and moves one joint in one
  direction at a slow constant rate by scripted joint commands (the simulated stand-in for P3's
  kinesthetic teaching). Each sample is ``s_i = [v_f, p_in]`` (eq. 1): the blob centre seen in
  the rendered image and the normalised joint readings; at least four samples each.
* :func:`record_object_motion`: 46 sequences of 30–60 samples of ``v_f`` while the cup moves
  horizontally, vertically or not at all in front of the head, which rests at home; the cup is
  always visible (P3 §II-C.2).

Only what the robot senses enters the sequences (blob centres from images and joint
readings); the cup positions are kept beside them for evaluation. Recordings are saved as HDF5
(one file, written atomically) with :func:`save_recording` and read back, validated, with
:func:`load_recording`.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from anticipation._atomic import atomic_path
from anticipation._seeding import SeedLike, resolve_rng
from anticipation.errors import ConfigError, DatasetError
from anticipation.sensing.blob import is_seen, largest_blob_center
from anticipation.world.head import (
    DT_S,
    HOME_JOINTS_RAD,
    CupMotion,
    HeadWorld,
    home_cup_position,
    normalise_joints,
)

BASIC_ACTIONS = ("idle", "left", "right", "down", "up")
"""Context order of the self-motion predictor (P3 Fig. 3 and §III-B.2)."""
_DIRECTIONS = {
    "idle": (0.0, 0.0),
    "left": (1.0, 0.0),  # yaw up = turn left
    "right": (-1.0, 0.0),
    "down": (0.0, 1.0),  # pitch up = look down
    "up": (0.0, -1.0),
}
KINDS = ("self-motion", "object")


@dataclass
class SequenceRecording:
    """A set of recorded sequences.

    Attributes:
        kind: ``"self-motion"`` (samples ``[v_x, v_y, p_yaw, p_pitch]``) or ``"object"``
            (samples ``[v_x, v_y]``).
        sequences: list of ``(T_k, D)`` float arrays in [0, 1].
        names: one label per sequence (``"left"``, ``"horizontal"``, ...).
        cup: list of ``(T_k, 3)`` ground-truth cup positions (m), evaluation only.
        metadata: protocol parameters and seed (JSON-able).
    """

    kind: str
    sequences: list[np.ndarray]
    names: list[str]
    cup: list[np.ndarray]
    metadata: dict = field(default_factory=dict)


def _sample(world: HeadWorld) -> np.ndarray:
    return largest_blob_center(world.observe())


def record_self_motion(
    n_samples: int = 8,
    step_deg: tuple[float, float] = (1.2, 1.0),
    distance_m: float = 0.55,
    seed: SeedLike = 0,
    world_kwargs: dict | None = None,
) -> SequenceRecording:
    """Record the five basic sequences idle, left, right, down, up (P3 §II-C.1, Fig. 3).

    Args:
        n_samples: samples per sequence, at least 4 (P3), default 8.
        step_deg: commanded joint change per 7 Hz sample (yaw, pitch) in degrees; the head
            "slowly" moves, default (1.2, 1.0).
        distance_m: distance of the fixed cup in front of the camera (m), default 0.55.
        seed: seed of the image noise.
        world_kwargs: further :class:`HeadWorld` arguments (e.g. ``image_noise``).

    Returns:
        A ``"self-motion"`` recording with sequences ``(n_samples, 4)``.
    """
    if n_samples < 4:
        raise ConfigError(f"record_self_motion: 'n_samples' is {n_samples}; allowed >= 4 (P3)")
    rng = resolve_rng(seed)
    cup_pos = home_cup_position(distance_m)
    world = HeadWorld(motion=CupMotion.static(cup_pos), seed=rng, **(world_kwargs or {}))
    step = np.radians(np.asarray(step_deg, dtype=float))
    seqs, cups = [], []
    for name in BASIC_ACTIONS:
        world.reset(HOME_JOINTS_RAD)
        direction = np.asarray(_DIRECTIONS[name])
        rows = []
        for k in range(n_samples):
            v = _sample(world)
            if not is_seen(v):
                raise DatasetError(
                    f"record_self_motion: the cup left the image in sequence {name!r} at sample "
                    f"{k}; decrease 'step_deg' ({step_deg}) or 'n_samples' ({n_samples})"
                )
            rows.append(np.concatenate([v, world.joints()]))
            world.command(normalise_joints(HOME_JOINTS_RAD + (k + 1) * step * direction))
            world.step(DT_S)
        seqs.append(np.array(rows))
        cups.append(np.repeat(cup_pos[None, :], n_samples, axis=0))
    meta = {
        "protocol": "p3-self-motion",
        "n_samples": n_samples,
        "step_deg": list(step_deg),
        "distance_m": distance_m,
        "sample_rate_hz": 1.0 / DT_S,
    }
    return SequenceRecording("self-motion", seqs, list(BASIC_ACTIONS), cups, meta)


def object_motion_plan(
    n_sequences: int = 46,
    length_range: tuple[int, int] = (30, 60),
    speed_range: tuple[float, float] = (0.006, 0.025),
    seed: SeedLike = 0,
) -> list[tuple[str, int, np.ndarray, np.ndarray]]:
    """Draw the cup motions of :func:`record_object_motion`.

    Returns:
        ``n_sequences`` tuples ``(name, length, start, end)`` with normalised image positions
        of the cup at the first and last sample (the head at home); names cycle through
        horizontal, vertical, idle (in the proportion 2 : 2 : 1).
    """
    rng = resolve_rng(seed)
    cycle = ("horizontal", "vertical", "horizontal", "vertical", "idle")
    plan = []
    for k in range(n_sequences):
        name = cycle[k % len(cycle)]
        length = int(rng.integers(length_range[0], length_range[1] + 1))
        if name == "idle":
            start = rng.uniform(0.15, 0.85, size=2)
            end = start.copy()
        else:
            axis = 0 if name == "horizontal" else 1
            speed = rng.uniform(*speed_range)
            span = min(speed * (length - 1), 0.75)
            start = rng.uniform(0.15, 0.85, size=2)
            sign = rng.choice([-1.0, 1.0])
            lo, hi = 0.1, 0.9
            start[axis] = rng.uniform(lo + span, hi) if sign < 0 else rng.uniform(lo, hi - span)
            end = start.copy()
            end[axis] = start[axis] + sign * span
        plan.append((name, length, start, end))
    return plan


def record_object_motion(
    n_sequences: int = 46,
    length_range: tuple[int, int] = (30, 60),
    speed_range: tuple[float, float] = (0.006, 0.025),
    distance_range: tuple[float, float] = (0.45, 0.7),
    seed: SeedLike = 0,
    world_kwargs: dict | None = None,
) -> SequenceRecording:
    """Record cup-motion sequences with the head at rest (P3 §II-C.2).

    Args:
        n_sequences: number of sequences, default 46 (P3).
        length_range: inclusive range of samples per sequence, default (30, 60) (P3).
        speed_range: image speed of moving cups (normalised units per sample).
        distance_range: distance of the cup from the camera (m).
        seed: seed of the motions and the image noise.
        world_kwargs: further :class:`HeadWorld` arguments.

    Returns:
        An ``"object"`` recording with sequences ``(T_k, 2)``.
    """
    rng = resolve_rng(seed)
    plan = object_motion_plan(n_sequences, length_range, speed_range, rng)
    world = HeadWorld(seed=rng, **(world_kwargs or {}))
    seqs, cups, names = [], [], []
    for name, length, start, end in plan:
        dist = rng.uniform(*distance_range)
        p0 = world.camera.point_at(start, dist, HOME_JOINTS_RAD)
        p1 = world.camera.point_at(end, dist, HOME_JOINTS_RAD)
        motion = (
            CupMotion.static(p0)
            if name == "idle"
            else CupMotion.linear(p0, p1, (length - 1) * DT_S)
        )
        world.motion = motion
        world.reset(HOME_JOINTS_RAD)
        rows, cup = [], []
        for k in range(length):
            v = _sample(world)
            if not is_seen(v):
                raise DatasetError(
                    f"record_object_motion: cup not seen in sequence {len(seqs)}, sample {k}"
                )
            rows.append(v)
            cup.append(motion.position(world.t))
            world.step(DT_S)
        seqs.append(np.array(rows))
        cups.append(np.array(cup))
        names.append(name)
    meta = {
        "protocol": "p3-object-motion",
        "n_sequences": n_sequences,
        "length_range": list(length_range),
        "speed_range": list(speed_range),
        "distance_range": list(distance_range),
        "sample_rate_hz": 1.0 / DT_S,
    }
    return SequenceRecording("object", seqs, names, cups, meta)


def save_recording(rec: SequenceRecording, path: str | os.PathLike) -> Path:
    """Write a recording to one HDF5 file atomically.

    Built in memory and written by Python, as ``explore.dataset.save_dataset`` does: on a full
    disk HDF5's own writer can crash the process, Python's write fails with a plain ``OSError``.
    """
    path = Path(path)
    with h5py.File(f"{path.name}.in-memory", "w", driver="core", backing_store=False) as f:
        f.attrs["format"] = "anticipation-p3-recording"
        f.attrs["format_version"] = 1
        f.attrs["kind"] = rec.kind
        f.attrs["names"] = json.dumps(rec.names)
        f.attrs["metadata"] = json.dumps(rec.metadata)
        f.create_dataset("samples", data=np.concatenate(rec.sequences).astype(np.float64))
        f.create_dataset("lengths", data=np.array([len(s) for s in rec.sequences], np.int64))
        f.create_dataset("cup", data=np.concatenate(rec.cup).astype(np.float64))
        f.flush()
        image = f.id.get_file_image()
    with atomic_path(path, suffix=".h5") as tmp:
        tmp.write_bytes(image)
    return path


def _names(text: str | None, source: str) -> list[str]:
    """The ``names`` attribute: a JSON list of strings, of bounded size."""
    from anticipation.explore.dataset import MAX_METADATA_CHARS

    problem = "is missing"
    if text is not None and len(text) > MAX_METADATA_CHARS:
        problem = f"is longer than {MAX_METADATA_CHARS} characters"
    elif text is not None:
        try:
            names = json.loads(text)
        except (ValueError, RecursionError):
            names = None
        if isinstance(names, list) and all(isinstance(n, str) for n in names):
            return names
        problem = "is not a JSON list of strings"
    raise DatasetError(f"{source}: attribute 'names' {problem}")


MAX_RECORDING_SAMPLES = 10_000_000
"""Most samples a recording file may declare (P3's recordings hold a few thousand)."""


def load_recording(path: str | os.PathLike, kind: str | None = None) -> SequenceRecording:
    """Read and validate a recording written by :func:`save_recording`.

    Read as untrusted input, with the same guards as the datasets
    (:mod:`anticipation.explore._h5_safety`): hard links only, no external storage or virtual
    datasets, declared sizes checked before anything is allocated, attributes of the right type,
    JSON attributes of bounded size and depth, read errors of damaged files as messages.

    Raises:
        DatasetError: not a recording, wrong kind, inconsistent shapes or values out of range.
    """
    from anticipation.explore import _h5_safety as H
    from anticipation.explore._h5_preflight import preflight
    from anticipation.explore.dataset import _parse_metadata

    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise DatasetError(f"{path}: not a file; expected a P3 recording (anticipation p3 record)")
    preflight(path, source)  # a file that hangs or crashes the HDF5 library is refused first
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise DatasetError(f"{path}: not a readable HDF5 file ({H.describe_error(exc)})") from None
    with f:
        if H.read_attr(f, source, "format", str) != "anticipation-p3-recording":
            raise DatasetError(f"{path}: attribute 'format' is not 'anticipation-p3-recording'")
        got = H.read_attr(f, source, "kind", str)
        if got not in KINDS or (kind is not None and got != kind):
            raise DatasetError(
                f"{path}: attribute 'kind' is {H.short(got)}; expected {kind or KINDS!r}"
            )
        dim = 4 if got == "self-motion" else 2
        fields = {}
        for name, dtype, width in (
            ("samples", np.float64, dim),
            ("lengths", np.int64, 1),
            ("cup", np.float64, 3),
        ):
            arr = H.read_dataset(f, source, name, dtype, name, MAX_RECORDING_SAMPLES, width)
            if arr is None:
                raise DatasetError(f"{path}: dataset {name!r} is missing")
            fields[name] = arr
        names = _names(H.read_attr(f, source, "names", str), source)
        meta = _parse_metadata(H.read_attr(f, source, "metadata", str) or "null", source)
    samples, lengths, cup = fields["samples"], fields["lengths"], fields["cup"]
    if samples.size == 0:
        raise DatasetError(f"{path}: dataset 'samples' is empty; a recording needs samples")
    if samples.ndim != 2 or samples.shape[1] != dim:
        raise DatasetError(
            f"{path}: dataset 'samples' has shape {samples.shape}; expected (N, {dim})"
        )
    if (
        lengths.ndim != 1
        or np.any(lengths < 0)
        or lengths.sum() != len(samples)
        or cup.shape != (len(samples), 3)
        or len(names) != len(lengths)
    ):
        raise DatasetError(
            f"{path}: datasets 'lengths', 'cup' and attribute 'names' disagree with 'samples'"
        )
    if not np.all(np.isfinite(samples)) or samples.min() < 0 or samples.max() > 1:
        raise DatasetError(f"{path}: dataset 'samples' has values outside [0, 1]")
    cuts = np.cumsum(lengths)[:-1]
    return SequenceRecording(got, np.split(samples, cuts), names, np.split(cup, cuts), meta)
