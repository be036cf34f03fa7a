"""The on-disk dataset of one exploration run: sensorimotor patterns ``(x_t, m_t, x_t+1)``.

A :class:`Dataset` holds the observations the robot made (``frames``: processed retina images of
P1 §3.2 or sector vectors of P2 §2.4) and the training patterns that link them: pattern ``i`` is
``frames[src[i]] --commands[i]--> frames[dst[i]]``. Frames are stored once even when a frame ends
one pattern and starts the next, and a zero-velocity pattern of P1 §3.1 is simply
``src[i] == dst[i]`` with command ``(0, 0)``.

Format: HDF5 (via ``h5py``). It is self-describing (names, shapes, dtypes, units and metadata
live in the file), readable from any language (C, C++, Julia, MATLAB, R, Rust, ``h5dump``), allows
partial reads (one slice of frames without loading the rest) and compresses chunk-wise (gzip,
lossless). ``.npz`` with a JSON sidecar splits one run over two files and reads whole arrays;
Zarr is a directory tree and less widespread outside Python.

Layout (``format_version`` 1; ``docs/datasets.md`` shows how to open it with h5py and xarray)::

    /                         attrs: format, format_version, kind ("retina" | "sectors"),
                                     content_hash (sha256 of the arrays), metadata (JSON),
                                     protocol (str), seed (int; absent when None),
                                     library_version (str): native copies for browsing
    /frame                    int64 (F,) dimension scale of the frame axis (0 .. F-1)
    /frames                   float32 (F, 40, 40) in [0, 1] or (F, 10) in px >= 0
    /patterns/pattern         int64 (N,) dimension scale of the pattern axis (0 .. N-1)
    /patterns/src, dst        int64 (N,) indices into frames
    /patterns/commands        float32 (N, 2) commanded (v_L, v_R), mm s-1
    /patterns/executed        float32 (N, 2) executed (measured) (v_L, v_R), mm s-1
    /patterns/sequence, step  int64 (N,) sequence id, interval number inside the sequence
    /evaluation_only/frame_pose   float64 (F, 3) ground-truth (x m, y m, heading rad); NaN where
                                  unknown (real recordings); attr evaluation_only = True
    /rgb                      uint8 (F, H, W, 3) raw camera frames (optional)

Every array has a ``description`` and ``units`` (UDUNITS form: ``mm s-1``, ``1`` for
dimensionless values; the pose gives ``component_units``) and each of its axes is an HDF5
dimension scale (``/frame``, ``/row``, ``/column`` or ``/sector``, ``/rgb_row``, ``/rgb_column``,
``/channel``, ``/patterns/pattern``, ``/patterns/wheel``, ``/evaluation_only/pose_component``),
so netCDF-4 readers see ``frames``, ``rgb`` and ``frame_pose`` on one frame axis and the pattern
arrays on one pattern axis. Images carry their ``orientation`` (:data:`IMAGE_ORIENTATION`).
Files written before the root copies became native types (JSON text) load the same: the loader
reads the ``metadata`` attribute only.

Ground-truth poses are only for scoring and bookkeeping: models and mental simulation never
read them (``docs/datasets.md``: mental simulation sees only observations and motor commands),
which the group name and the ``evaluation_only`` attribute make explicit.

Files are written atomically (:mod:`anticipation._atomic`); :func:`load_dataset` validates every
field and raises :class:`~anticipation.errors.DatasetError` naming the file, the field, the bad
shape/dtype/value and the allowed range.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from anticipation import __version__
from anticipation._atomic import atomic_path
from anticipation._seeding import SeedLike, resolve_rng
from anticipation.errors import DatasetError
from anticipation.explore._h5_preflight import preflight
from anticipation.explore._h5_safety import describe_error, read_attr, read_dataset, short

FORMAT = "anticipation-dataset"
FORMAT_VERSION = 1
KINDS = ("retina", "sectors")
"""``retina``: frames (F, 40, 40) in [0, 1] (P1); ``sectors``: frames (F, 10) in px (P2)."""
RETINA_SHAPE = (40, 40)
N_SECTORS = 10
MAX_WHEEL_SPEED_MM_S = 1500.0
"""Allowed |wheel speed| in a dataset (mm/s); the Pioneer 2-AT tops out near 700 mm/s."""
MAX_SECTOR_PX = 1e4
"""Allowed sector distance (px); any camera image is far smaller."""
REQUIRED_METADATA = ("protocol", "seed", "library_version")
EVAL_GROUP = "evaluation_only"

_MEMORY = "<in-memory dataset>"


def _fail(source: str, fieldname: str, problem: str) -> DatasetError:
    return DatasetError(f"{source}: field '{fieldname}' {problem}")


def _check_array(
    source: str,
    name: str,
    arr: Any,
    dtype: np.dtype | type,
    shape: tuple[int | None, ...],
    shape_text: str,
) -> np.ndarray:
    """Check dtype and shape (``None`` = any length) and return ``arr`` as an ndarray."""
    if not isinstance(arr, np.ndarray):
        raise _fail(source, name, f"is a {type(arr).__name__}; expected a numpy array")
    if arr.dtype != np.dtype(dtype):
        raise _fail(source, name, f"has dtype {arr.dtype}; expected {np.dtype(dtype)}")
    if arr.ndim != len(shape) or any(
        want is not None and got != want for got, want in zip(arr.shape, shape, strict=False)
    ):
        raise _fail(source, name, f"has shape {arr.shape}; expected {shape_text}")
    return arr


def _check_range(
    source: str, name: str, arr: np.ndarray, low: float, high: float, allow_nan: bool = False
) -> None:
    """Check that every value of ``arr`` lies in ``[low, high]`` (NaN only if ``allow_nan``)."""
    if arr.size == 0:
        return
    flat = arr.reshape(-1)
    if flat.dtype.kind == "f":
        nan = np.isnan(flat)
        bad = (~np.isfinite(flat) & ~(nan & allow_nan)) | (flat < low) | (flat > high)
    else:
        bad = (flat < low) | (flat > high)
    if np.any(bad):
        first = flat[np.flatnonzero(bad)[0]]
        nan_note = " (or NaN)" if allow_nan else ""
        raise _fail(
            source,
            name,
            f"has {int(bad.sum())} value(s) outside the allowed range [{low:g}, {high:g}]"
            f"{nan_note}, e.g. {first.item()!r}",
        )


@dataclass(eq=False)
class Dataset:
    """Sensorimotor patterns of one exploration run (or one imported recording).

    Pattern ``i`` is ``frames[src[i]] --commands[i]--> frames[dst[i]]`` (one 2 s interval).

    Attributes:
        frames: float32 ``(F, 40, 40)`` processed retina images in [0, 1], 1 = obstacle (P1 §3.2),
            or float32 ``(F, 10)`` sector distances in pixels, >= 0 (P2 §2.4).
        frame_pose: float64 ``(F, 3)`` ground-truth robot pose ``(x m, y m, heading rad)`` when
            each frame was taken; evaluation and bookkeeping only; NaN where unknown.
        src: int64 ``(N,)`` index of each pattern's start frame.
        dst: int64 ``(N,)`` index of each pattern's end frame (``== src`` for zero-velocity).
        commands: float32 ``(N, 2)`` commanded wheel speeds ``(v_L, v_R)`` in mm/s.
        executed: float32 ``(N, 2)`` executed (measured, noisy) wheel speeds in mm/s.
        sequence: int64 ``(N,)`` id of the constant-velocity sequence / recording series.
        step: int64 ``(N,)`` number of the interval inside its sequence whose motion the
            pattern shows (intervals counted from 1; ``0`` for the added zero-velocity patterns).
        metadata: JSON-able dict; must contain ``protocol``, ``seed`` and ``library_version``.
        rgb: optional uint8 ``(F, H, W, 3)`` raw camera frames.

    Raises:
        DatasetError: on construction, when a field has the wrong dtype, shape or range.
    """

    frames: np.ndarray
    frame_pose: np.ndarray
    src: np.ndarray
    dst: np.ndarray
    commands: np.ndarray
    executed: np.ndarray
    sequence: np.ndarray
    step: np.ndarray
    metadata: dict[str, Any] = field(default_factory=dict)
    rgb: np.ndarray | None = None

    def __post_init__(self) -> None:
        validate(self, _MEMORY)

    # ------------------------------------------------------------------ views
    @property
    def kind(self) -> str:
        """``"retina"`` for (F, 40, 40) frames, ``"sectors"`` for (F, 10) frames."""
        return "retina" if self.frames.ndim == 3 else "sectors"

    @property
    def n_patterns(self) -> int:
        """Number of patterns ``N``."""
        return int(self.src.shape[0])

    @property
    def n_frames(self) -> int:
        """Number of stored frames ``F``."""
        return int(self.frames.shape[0])

    @property
    def inputs(self) -> np.ndarray:
        """Start observation of each pattern, ``frames[src]``: (N, 40, 40) or (N, 10)."""
        return self.frames[self.src]

    @property
    def targets(self) -> np.ndarray:
        """End observation of each pattern, ``frames[dst]``: (N, 40, 40) or (N, 10)."""
        return self.frames[self.dst]

    @property
    def is_zero_velocity(self) -> np.ndarray:
        """Bool mask ``(N,)`` of the added zero-velocity patterns (``(0, 0)``, ``src == dst``)."""
        return np.all(self.commands == 0, axis=1) & (self.src == self.dst)

    @property
    def content_hash(self) -> str:
        """SHA-256 (hex) of the arrays, independent of metadata and library version."""
        return content_hash(self)

    # ------------------------------------------------------------- subsetting
    def subset(self, patterns: np.ndarray) -> Dataset:
        """Return a new dataset with the patterns at ``patterns`` (int indices or bool mask).

        Frames no longer referenced are dropped and ``src``/``dst`` renumbered.
        """
        idx = np.arange(self.n_patterns)[np.asarray(patterns)]
        used = np.unique(np.concatenate([self.src[idx], self.dst[idx]]))
        remap = np.full(self.n_frames, -1, dtype=np.int64)
        remap[used] = np.arange(used.size, dtype=np.int64)
        return Dataset(
            frames=self.frames[used],
            frame_pose=self.frame_pose[used],
            src=remap[self.src[idx]],
            dst=remap[self.dst[idx]],
            commands=self.commands[idx],
            executed=self.executed[idx],
            sequence=self.sequence[idx],
            step=self.step[idx],
            metadata=json.loads(json.dumps(self.metadata)),
            rgb=None if self.rgb is None else self.rgb[used],
        )

    def split_by_sequence(self, fraction: float, rng: SeedLike = None) -> tuple[Dataset, Dataset]:
        """Split whole sequences into ``(train, held_out)``.

        Patterns of one sequence share frames and are strongly correlated, so a fair held-out
        set never contains a sequence that is also in the training set.

        Args:
            fraction: share of sequences held out, in (0, 1); at least one sequence goes to each
                side.
            rng: seed or generator choosing the held-out sequences.

        Returns:
            ``(train, held_out)``, each a :class:`Dataset` with renumbered frames; their
            metadata record ``split`` (``"train"``/``"held_out"``, the fraction, the parent's
            content hash).

        Raises:
            DatasetError: ``fraction`` outside (0, 1) or fewer than two sequences.
        """
        if not (isinstance(fraction, float | int) and 0.0 < float(fraction) < 1.0):
            raise DatasetError(
                f"split_by_sequence: 'fraction' must be a float in (0, 1); got {fraction!r}"
            )
        seqs = np.unique(self.sequence)
        if seqs.size < 2:
            raise DatasetError(
                f"split_by_sequence: need at least 2 sequences to split; the dataset has "
                f"{seqs.size}"
            )
        gen = resolve_rng(rng)
        n_out = int(np.clip(round(float(fraction) * seqs.size), 1, seqs.size - 1))
        held = gen.choice(seqs, size=n_out, replace=False)
        mask = np.isin(self.sequence, held)
        parent = self.content_hash
        train, out = self.subset(~mask), self.subset(mask)
        for part, name in ((train, "train"), (out, "held_out")):
            part.metadata["split"] = {"part": name, "fraction": float(fraction), "parent": parent}
        return train, out

    def replace(self, **changes: Any) -> Dataset:
        """Return a copy with some fields replaced (validated again)."""
        return dataclasses.replace(self, **changes)


# ---------------------------------------------------------------- validation
def validate(ds: Dataset, source: str | os.PathLike = _MEMORY) -> None:
    """Check every field of ``ds``; raise :class:`DatasetError` naming ``source`` and the field.

    Checks: dtypes and shapes as documented on :class:`Dataset`, equal lengths, ``src``/``dst``
    inside ``[0, F)``, retina values in [0, 1], sector values >= 0 and finite, wheel speeds within
    ±:data:`MAX_WHEEL_SPEED_MM_S`, ``sequence``/``step`` >= 0, poses finite or NaN, and the
    required metadata keys.
    """
    source = str(source)
    frames = ds.frames
    if not isinstance(frames, np.ndarray):
        raise _fail(source, "frames", f"is a {type(frames).__name__}; expected a numpy array")
    if frames.dtype != np.float32:
        raise _fail(source, "frames", f"has dtype {frames.dtype}; expected float32")
    if frames.ndim == 3 and frames.shape[1:] == RETINA_SHAPE:
        _check_range(source, "frames", frames, 0.0, 1.0)
    elif frames.ndim == 2 and frames.shape[1] == N_SECTORS:
        _check_range(source, "frames", frames, 0.0, MAX_SECTOR_PX)
    else:
        raise _fail(
            source,
            "frames",
            f"has shape {frames.shape}; expected (F, 40, 40) retina images or (F, 10) sectors",
        )
    n_frames = frames.shape[0]
    _check_array(source, "frame_pose", ds.frame_pose, np.float64, (n_frames, 3), f"({n_frames}, 3)")
    _check_range(source, "frame_pose", ds.frame_pose, -1e6, 1e6, allow_nan=True)
    src = _check_array(source, "src", ds.src, np.int64, (None,), "(N,)")
    n = src.shape[0]
    for name in ("dst", "sequence", "step"):
        _check_array(source, name, getattr(ds, name), np.int64, (n,), f"({n},) like 'src'")
    for name in ("commands", "executed"):
        arr = _check_array(source, name, getattr(ds, name), np.float32, (n, 2), f"({n}, 2)")
        _check_range(source, name, arr, -MAX_WHEEL_SPEED_MM_S, MAX_WHEEL_SPEED_MM_S)
    for name in ("src", "dst"):
        _check_range(source, name, getattr(ds, name), 0, n_frames - 1)
    for name in ("sequence", "step"):
        _check_range(source, name, getattr(ds, name), 0, np.iinfo(np.int64).max)
    if ds.rgb is not None:
        _check_array(
            source, "rgb", ds.rgb, np.uint8, (n_frames, None, None, 3), f"({n_frames}, H, W, 3)"
        )
    if not isinstance(ds.metadata, dict):
        raise _fail(source, "metadata", f"is a {type(ds.metadata).__name__}; expected a dict")
    missing = [k for k in REQUIRED_METADATA if k not in ds.metadata]
    if missing:
        raise _fail(
            source, "metadata", f"lacks the key(s) {missing}; required: {list(REQUIRED_METADATA)}"
        )
    try:
        json.dumps(ds.metadata)
    except (TypeError, ValueError) as exc:
        raise _fail(source, "metadata", f"is not JSON-serialisable ({exc})") from exc


MIN_TRAINING_PATTERNS = 2
"""Fewest patterns a forward model is trained on (one pattern cannot show any dependence)."""


def check_trainable(ds: Dataset, source: str | os.PathLike = _MEMORY) -> Dataset:
    """Refuse a valid but degenerate dataset before a model is trained on it; return ``ds``.

    A file can pass :func:`validate` yet hold nothing to learn from; training on it would
    "succeed" (exit 0) with a meaningless model. Refused: no frames, fewer than
    :data:`MIN_TRAINING_PATTERNS` patterns, all frames identical (constant images or sector
    vectors), and only zero-velocity patterns (no movement to learn).

    Args:
        ds: the dataset (already validated, e.g. by :func:`load_dataset`).
        source: the file's name for messages.

    Raises:
        DatasetError: naming the file, the field and what training needs.
    """
    source = str(source)
    if ds.n_frames == 0:
        raise _fail(source, "frames", "holds 0 images; training needs at least 2 distinct ones")
    if ds.n_patterns < MIN_TRAINING_PATTERNS:
        raise _fail(
            source,
            "patterns/src",
            f"holds {ds.n_patterns} pattern(s); training needs at least {MIN_TRAINING_PATTERNS}",
        )
    used = np.unique(np.concatenate([ds.src, ds.dst]))
    first = ds.frames[used[0]]
    if all(np.array_equal(ds.frames[i], first) for i in used[1:]):
        raise _fail(
            source,
            "frames",
            f"holds {used.size} frame(s) used by patterns, all identical (constant images); "
            "training needs frames that differ",
        )
    if bool(np.all(ds.is_zero_velocity)):
        raise _fail(
            source,
            "patterns/commands",
            f"holds only zero-velocity patterns ({ds.n_patterns}); training needs patterns "
            "with movement",
        )
    return ds


def load_training_dataset(path: str | os.PathLike, kind: str | None = None) -> Dataset:
    """:func:`load_dataset` then :func:`check_trainable`: the loader for ``train`` commands."""
    return check_trainable(load_dataset(path, kind), path)


def content_hash(ds: Dataset) -> str:
    """SHA-256 (hex) over the arrays of ``ds`` (names, dtypes, shapes and bytes, fixed order)."""
    h = hashlib.sha256()
    for name in (
        "frames",
        "frame_pose",
        "src",
        "dst",
        "commands",
        "executed",
        "sequence",
        "step",
        "rgb",
    ):
        arr = getattr(ds, name)
        if arr is None:
            continue
        arr = np.ascontiguousarray(arr)
        h.update(f"{name}:{arr.dtype.str}:{arr.shape};".encode())
        h.update(arr.tobytes())
    return h.hexdigest()


# ----------------------------------------------------------------------- I/O
def _chunks(shape: tuple[int, ...]) -> tuple[int, ...] | None:
    if shape[0] == 0:
        return None
    per = max(1, min(shape[0], (1 << 20) // max(1, int(np.prod(shape[1:])) * 4)))
    return (per, *shape[1:])


IMAGE_ORIENTATION = (
    "row 0 is the robot's front (image up = robot forward); mirror reversed: the robot's left "
    "lies at larger column indices (image right)"
)
"""The ``orientation`` attribute of ``/frames`` (retina) and ``/rgb``: the camera's orientation,
kept by the retina (:mod:`anticipation.sensing.retina`)."""
SECTOR_ORIENTATION = (
    "sector k is centred on the robot-frame bearing -36 deg * k: 0 = front, numbers run "
    "clockwise seen from above (1-4 right, 5 back, 6-9 left)"
)
"""The ``orientation`` attribute of ``/frames`` (sectors), :mod:`anticipation.sensing.sectors`."""

_DIMENSIONLESS = "1"
"""UDUNITS' unit of dimensionless quantities (indices, counts, grey values in [0, 1])."""


def _root_attr(value: Any) -> Any:
    """A metadata value as a native HDF5 attribute: numbers, text and flags as themselves.

    ``None`` has no HDF5 type and gives ``None`` (the attribute is left out); lists and dicts
    are written as JSON text (their structure stays in the ``metadata`` attribute).
    """
    if value is None:
        return None
    if isinstance(value, bool | int | float | str):
        return value
    return json.dumps(value, sort_keys=True)


def _scale(
    group: h5py.Group, name: str, values: np.ndarray, description: str, units: str | None = None
) -> h5py.Dataset:
    """Write the coordinate ``values`` of dimension ``name`` as an HDF5 dimension scale."""
    d = group.create_dataset(name, data=values)
    d.make_scale(name)
    d.attrs["description"] = description
    if units is not None:
        d.attrs["units"] = units
    return d


def _attach(dset: h5py.Dataset, *scales: h5py.Dataset) -> None:
    """Label each axis of ``dset`` with its dimension scale (shared axes share a scale)."""
    for axis, scale in enumerate(scales):
        dset.dims[axis].attach_scale(scale)


def _describe(dset: h5py.Dataset, description: str, units: str | None, **extra: Any) -> None:
    dset.attrs["description"] = description
    if units is not None:
        dset.attrs["units"] = units
    for key, value in extra.items():
        dset.attrs[key] = value


def save_dataset(ds: Dataset, path: str | os.PathLike, *, compression: int = 4) -> Path:
    """Write ``ds`` to ``path`` (HDF5) atomically and return the path.

    The file is self-describing (``docs/datasets.md``): root attributes ``protocol``, ``seed``
    and ``library_version`` as native HDF5 types, every array with a ``description`` and
    ``units`` (UDUNITS form, e.g. ``mm s-1``), and every axis labelled by an HDF5 dimension
    scale, so netCDF-4 tools (``xarray.open_dataset(path, engine="h5netcdf")``) see the shared
    axes: ``frames``, ``rgb`` and ``evaluation_only/frame_pose`` on the one ``frame`` axis, the
    pattern arrays on the ``patterns/pattern`` axis.

    Args:
        ds: the dataset (validated again before writing).
        path: destination file, conventionally ``*.h5``; replaced only when complete.
        compression: gzip level 0–9 for the frame and RGB arrays (0 = none).
    """
    validate(ds)
    path = Path(path)
    digest = content_hash(ds)
    n_frames, n = ds.n_frames, ds.n_patterns
    # HDF5 builds the file in memory and Python writes it to disk: on a full disk HDF5's own
    # writer raises a RuntimeError (not an OSError) and then crashes the process with a
    # segfault when the half-closed file is collected (HDF5 2.0, h5py 3.16); Python's write
    # fails with a plain OSError (ENOSPC), and the atomic writer removes the temporary.
    with h5py.File(f"{path.name}.in-memory", "w", driver="core", backing_store=False) as f:
        f.attrs["format"] = FORMAT
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["kind"] = ds.kind
        f.attrs["content_hash"] = digest
        f.attrs["metadata"] = json.dumps(ds.metadata, sort_keys=True)
        for key in REQUIRED_METADATA:
            value = _root_attr(ds.metadata[key])
            if value is not None:
                f.attrs[key] = value
        gz = {"compression": "gzip", "compression_opts": compression} if compression else {}
        frame = _scale(
            f, "frame", np.arange(n_frames, dtype=np.int64), "frame index", _DIMENSIONLESS
        )
        d = f.create_dataset("frames", data=ds.frames, chunks=_chunks(ds.frames.shape), **gz)
        if ds.kind == "retina":
            row = _scale(f, "row", np.arange(RETINA_SHAPE[0]), "retina row", _DIMENSIONLESS)
            col = _scale(f, "column", np.arange(RETINA_SHAPE[1]), "retina column", _DIMENSIONLESS)
            _attach(d, frame, row, col)
            _describe(
                d,
                "processed retina image (P1 §3.2): 0 = white (no red), 1 = black (obstacle)",
                _DIMENSIONLESS,
                orientation=IMAGE_ORIENTATION,
            )
        else:
            sector = _scale(f, "sector", np.arange(N_SECTORS), "sector number", _DIMENSIONLESS)
            sector.attrs["bearing_deg"] = -36.0 * np.arange(N_SECTORS)
            _attach(d, frame, sector)
            _describe(
                d,
                "distance from the robot's centre to the nearest red obstacle per sector "
                "(P2 §2.4), in camera image pixels",
                _DIMENSIONLESS,
                unit_of_measure="camera image pixel",
                orientation=SECTOR_ORIENTATION,
            )
        if ds.rgb is not None:
            r = f.create_dataset("rgb", data=ds.rgb, chunks=_chunks(ds.rgb.shape), **gz)
            height, width = ds.rgb.shape[1:3]
            _attach(
                r,
                frame,
                _scale(f, "rgb_row", np.arange(height), "camera image row", _DIMENSIONLESS),
                _scale(f, "rgb_column", np.arange(width), "camera image column", _DIMENSIONLESS),
                _scale(
                    f,
                    "channel",
                    np.array(["R", "G", "B"], dtype=h5py.string_dtype()),
                    "colour channel",
                ),
            )
            _describe(
                r, "raw camera frame, 8-bit RGB", _DIMENSIONLESS, orientation=IMAGE_ORIENTATION
            )
        g = f.create_group("patterns")
        g.attrs["meaning"] = "pattern i: frames[src[i]] --commands[i]--> frames[dst[i]]"
        pattern = _scale(g, "pattern", np.arange(n, dtype=np.int64), "pattern index", "1")
        wheel = _scale(
            g, "wheel", np.array(["left", "right"], dtype=h5py.string_dtype()), "wheel (v_L, v_R)"
        )
        texts = {
            "src": "index into /frame of each pattern's start frame",
            "dst": "index into /frame of each pattern's end frame (== src for zero velocity)",
            "sequence": "id of the pattern's constant-velocity sequence or recording series",
            "step": "number of the interval inside its sequence (from 1; 0 = added "
            "zero-velocity pattern)",
        }
        for name, text in texts.items():
            p = g.create_dataset(name, data=getattr(ds, name))
            _attach(p, pattern)
            _describe(p, text, _DIMENSIONLESS)
        for name, text in (
            ("commands", "commanded wheel speeds (v_L, v_R)"),
            ("executed", "executed (measured) wheel speeds (v_L, v_R)"),
        ):
            p = g.create_dataset(name, data=getattr(ds, name))
            _attach(p, pattern, wheel)
            _describe(p, text, "mm s-1")
        e = f.create_group(EVAL_GROUP)
        e.attrs["evaluation_only"] = True
        e.attrs["note"] = "ground truth for scoring only; models never read it"
        component = _scale(
            e,
            "pose_component",
            np.array(["x", "y", "heading"], dtype=h5py.string_dtype()),
            "pose component: x (m), y (m), heading (rad), world frame",
        )
        component.attrs["component_units"] = ["m", "m", "rad"]
        p = e.create_dataset("frame_pose", data=ds.frame_pose)
        _attach(p, frame, component)
        _describe(
            p,
            "ground-truth robot pose when each frame was taken, world frame; NaN where unknown",
            None,
            evaluation_only=True,
            component_units=["m", "m", "rad"],
        )
        f.flush()
        image = f.id.get_file_image()
    with atomic_path(path, suffix=".h5") as tmp:
        tmp.write_bytes(image)
    return path


MAX_ROWS = 100_000_000
"""Most frames or patterns a file may declare (the paper's datasets hold about 10⁴)."""
MAX_METADATA_CHARS = 16 << 20
"""Longest metadata JSON text (characters) a file may hold."""
MAX_METADATA_DEPTH = 32
"""Deepest nesting of lists and dicts in the metadata (the library writes 3 levels)."""
_FIELDS = (
    # (HDF5 path, Dataset field, dtype, most values per row)
    ("frames", "frames", np.float32, 4096),
    (f"{EVAL_GROUP}/frame_pose", "frame_pose", np.float64, 64),
    ("patterns/src", "src", np.int64, 64),
    ("patterns/dst", "dst", np.int64, 64),
    ("patterns/commands", "commands", np.float32, 64),
    ("patterns/executed", "executed", np.float32, 64),
    ("patterns/sequence", "sequence", np.int64, 64),
    ("patterns/step", "step", np.int64, 64),
    ("rgb", "rgb", np.uint8, 4096 * 4096 * 4),
)


def _json_depth(value: Any) -> int:
    """Nesting depth of lists/dicts in ``value`` (iterative: no recursion on hostile input)."""
    depth, stack = 0, [(value, 1)]
    while stack:
        item, d = stack.pop()
        if isinstance(item, dict | list):
            depth = max(depth, d)
            if d > MAX_METADATA_DEPTH:
                break
            stack.extend((v, d + 1) for v in (item.values() if isinstance(item, dict) else item))
    return depth


def _parse_metadata(text: Any, source: str) -> dict[str, Any]:
    """Parse the ``metadata`` attribute: a JSON object of bounded size and depth."""
    if len(text) > MAX_METADATA_CHARS:
        raise _fail(
            source,
            "metadata",
            f"is {len(text)} characters of JSON; allowed: at most {MAX_METADATA_CHARS}",
        )
    try:
        metadata = json.loads(text)
    except RecursionError:
        metadata = None  # nested deeper than the parser allows: reported below as too deep
        depth = MAX_METADATA_DEPTH + 1
    except ValueError as exc:
        raise _fail(source, "metadata", f"is not valid JSON ({describe_error(exc)})") from None
    else:
        depth = _json_depth(metadata)
    if depth > MAX_METADATA_DEPTH:
        raise _fail(
            source,
            "metadata",
            f"nests lists/objects more than {MAX_METADATA_DEPTH} levels deep; allowed: at most "
            f"{MAX_METADATA_DEPTH}",
        )
    if not isinstance(metadata, dict):
        raise _fail(source, "metadata", f"is JSON {short(metadata)}; expected a JSON object")
    return metadata


def _read_header(f: h5py.File, source: str, kind: str | None) -> tuple[str, dict[str, Any], Any]:
    """Check the root attributes; return ``(kind, metadata, content_hash)``."""
    fmt = read_attr(f, source, "format", str)
    if fmt != FORMAT:
        raise _fail(source, "format", f"is {short(fmt)}; expected {FORMAT!r}")
    version = read_attr(f, source, "format_version", int)
    if version != FORMAT_VERSION:
        raise _fail(
            source,
            "format_version",
            f"is {short(version)}; this library reads {FORMAT_VERSION}",
        )
    stored_kind = read_attr(f, source, "kind", str)
    if stored_kind not in KINDS:
        raise _fail(source, "kind", f"is {short(stored_kind)}; expected one of {KINDS}")
    if kind is not None and stored_kind != kind:
        raise _fail(source, "kind", f"is {stored_kind!r}; the caller needs {kind!r} data")
    text = read_attr(f, source, "metadata", str)
    if text is None:
        raise _fail(source, "metadata", "is missing; expected a JSON object")
    stored_hash = read_attr(f, source, "content_hash", str)
    if stored_hash is None:
        raise _fail(source, "content_hash", "is missing; expected a sha256 hex digest")
    return stored_kind, _parse_metadata(text, source), stored_hash


def load_dataset(path: str | os.PathLike, kind: str | None = None) -> Dataset:
    """Read and validate a dataset written by :func:`save_dataset`.

    The file is treated as untrusted (:mod:`anticipation.explore._h5_safety`): a child process
    reads its metadata first, so a corruption that makes HDF5 loop forever or crash is refused
    instead of hanging this process (:mod:`anticipation.explore._h5_preflight`; switched off
    with ``ANTICIPATION_H5_PREFLIGHT=0``); only data inside the file itself is read (no
    external storage, external or soft links, virtual datasets or filter plugins), every
    declared shape is checked against limits before anything is allocated, attributes must
    have their documented types and the metadata JSON is bounded in size
    (:data:`MAX_METADATA_CHARS`) and depth (:data:`MAX_METADATA_DEPTH`).

    Args:
        path: the HDF5 file.
        kind: ``"retina"`` or ``"sectors"`` to insist on one kind; ``None`` accepts both.

    Returns:
        The :class:`Dataset` (all arrays in memory).

    Raises:
        DatasetError: a file whose metadata hangs or crashes the checking process, not a
            readable HDF5 file, wrong format or version, wrong kind, a missing
            field, a refused storage layout, a declared size beyond the limits, an attribute of
            the wrong type, a damaged chunk, a wrong shape/dtype/range, or a content hash that
            does not match the arrays.
    """
    path = Path(path)
    source = str(path)
    if kind is not None and kind not in KINDS:
        raise DatasetError(f"load_dataset: 'kind' must be one of {KINDS} or None; got {kind!r}")
    if not path.is_file():
        raise DatasetError(f"{source}: no such dataset file")
    preflight(path, source)  # a file that hangs or crashes HDF5 is refused here
    try:
        f = h5py.File(path, "r")
    except (OSError, RuntimeError, ValueError) as exc:
        raise DatasetError(f"{source}: not a readable HDF5 file ({describe_error(exc)})") from None
    with f:
        stored_kind, metadata, stored_hash = _read_header(f, source, kind)
        arrays: dict[str, Any] = {}
        for h5_path, name, dtype, per_row in _FIELDS:
            arr = read_dataset(f, source, h5_path, dtype, name, MAX_ROWS, per_row)
            if arr is None and name != "rgb":
                raise _fail(source, h5_path, "is missing")
            arrays[name] = arr
    try:
        ds = Dataset(**arrays, metadata=metadata)
    except DatasetError as exc:
        raise DatasetError(str(exc).replace(_MEMORY, source, 1)) from None
    if ds.kind != stored_kind:
        raise _fail(source, "kind", f"is {stored_kind!r} but 'frames' has shape {ds.frames.shape}")
    digest = content_hash(ds)
    if stored_hash != digest:
        raise _fail(
            source,
            "content_hash",
            f"is {stored_hash[:12]}… but the arrays hash to {digest[:12]}…; the file was "
            "modified or corrupted",
        )
    return ds


def stored_content_hash(path: str | os.PathLike) -> str:
    """The ``content_hash`` root attribute of a dataset file, without reading the arrays.

    For naming a model's training file (:func:`anticipation.models.io.training_data`) where the
    file was loaded, and so checked against this hash, before.

    Raises:
        DatasetError: not a readable HDF5 file, or no string ``content_hash`` attribute.
    """
    source = str(path)
    preflight(path, source)  # free for a file loaded before in this process
    try:
        f = h5py.File(path, "r")
    except (OSError, RuntimeError, ValueError) as exc:
        raise DatasetError(f"{source}: not a readable HDF5 file ({describe_error(exc)})") from None
    with f:
        digest = read_attr(f, source, "content_hash", str)
    if digest is None:
        raise _fail(source, "content_hash", "is missing; expected a sha256 hex digest")
    return digest


def new_metadata(protocol: str, seed: int | None, **extra: Any) -> dict[str, Any]:
    """Return a metadata dict with the required keys (``library_version`` filled in)."""
    return {"protocol": protocol, "seed": seed, "library_version": __version__, **extra}
