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

Layout (``format_version`` 1)::

    /                         attrs: format, format_version, kind ("retina" | "sectors"),
                                     content_hash (sha256 of the arrays), metadata (JSON),
                                     protocol, seed, library_version (copies for browsing)
    /frames                   float32 (F, 40, 40) in [0, 1] or (F, 10) in px >= 0
    /patterns/src, dst        int64 (N,) indices into frames
    /patterns/commands        float32 (N, 2) commanded (v_L, v_R), mm/s
    /patterns/executed        float32 (N, 2) executed (measured) (v_L, v_R), mm/s
    /patterns/sequence, step  int64 (N,) sequence id, interval number inside the sequence
    /evaluation_only/frame_pose   float64 (F, 3) ground-truth (x m, y m, heading rad); NaN where
                                  unknown (real recordings); attr evaluation_only = True
    /rgb                      uint8 (F, H, W, 3) raw camera frames (optional)

Ground-truth poses are only for scoring and bookkeeping: models and mental simulation never
read them (DESIGN.md), which the group name and the ``evaluation_only`` attribute make explicit.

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


def save_dataset(ds: Dataset, path: str | os.PathLike, *, compression: int = 4) -> Path:
    """Write ``ds`` to ``path`` (HDF5) atomically and return the path.

    Args:
        ds: the dataset (validated again before writing).
        path: destination file, conventionally ``*.h5``; replaced only when complete.
        compression: gzip level 0–9 for the frame and RGB arrays (0 = none).
    """
    validate(ds)
    path = Path(path)
    digest = content_hash(ds)
    with atomic_path(path, suffix=".h5") as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["kind"] = ds.kind
        f.attrs["content_hash"] = digest
        f.attrs["metadata"] = json.dumps(ds.metadata, sort_keys=True)
        for key in REQUIRED_METADATA:
            f.attrs[key] = json.dumps(ds.metadata[key])
        gz = {"compression": "gzip", "compression_opts": compression} if compression else {}
        d = f.create_dataset("frames", data=ds.frames, chunks=_chunks(ds.frames.shape), **gz)
        d.attrs["units"] = "gray value in [0, 1], 1 = obstacle" if ds.kind == "retina" else "px"
        g = f.create_group("patterns")
        g.attrs["meaning"] = "pattern i: frames[src[i]] --commands[i]--> frames[dst[i]]"
        for name in ("src", "dst", "sequence", "step"):
            g.create_dataset(name, data=getattr(ds, name))
        for name in ("commands", "executed"):
            g.create_dataset(name, data=getattr(ds, name)).attrs["units"] = "mm/s (v_L, v_R)"
        e = f.create_group(EVAL_GROUP)
        e.attrs["evaluation_only"] = True
        e.attrs["note"] = "ground truth for scoring only; models never read it"
        p = e.create_dataset("frame_pose", data=ds.frame_pose)
        p.attrs["evaluation_only"] = True
        p.attrs["units"] = "x m, y m, heading rad (world frame)"
        if ds.rgb is not None:
            f.create_dataset("rgb", data=ds.rgb, chunks=_chunks(ds.rgb.shape), **gz)
    return path


def _read(f: h5py.File, source: str, name: str) -> np.ndarray:
    if name not in f:
        raise _fail(source, name, "is missing")
    obj = f[name]
    if not isinstance(obj, h5py.Dataset):
        raise _fail(source, name, "is not an array")
    return obj[()]


def _attr(f: h5py.File, name: str) -> Any:
    value = f.attrs.get(name)
    return value.item() if isinstance(value, np.generic) else value


def load_dataset(path: str | os.PathLike, kind: str | None = None) -> Dataset:
    """Read and validate a dataset written by :func:`save_dataset`.

    Args:
        path: the HDF5 file.
        kind: ``"retina"`` or ``"sectors"`` to insist on one kind; ``None`` accepts both.

    Returns:
        The :class:`Dataset` (all arrays in memory).

    Raises:
        DatasetError: not a readable HDF5 file, wrong format or version, wrong kind, a missing
            field, a wrong shape/dtype/range, or a content hash that does not match the arrays.
    """
    path = Path(path)
    source = str(path)
    if kind is not None and kind not in KINDS:
        raise DatasetError(f"load_dataset: 'kind' must be one of {KINDS} or None; got {kind!r}")
    if not path.is_file():
        raise DatasetError(f"{source}: no such dataset file")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise DatasetError(f"{source}: not a readable HDF5 file ({exc})") from exc
    with f:
        fmt = _attr(f, "format")
        if fmt != FORMAT:
            raise _fail(source, "format", f"is {fmt!r}; expected {FORMAT!r}")
        version = _attr(f, "format_version")
        if version != FORMAT_VERSION:
            raise _fail(
                source, "format_version", f"is {version!r}; this library reads {FORMAT_VERSION}"
            )
        stored_kind = _attr(f, "kind")
        if stored_kind not in KINDS:
            raise _fail(source, "kind", f"is {stored_kind!r}; expected one of {KINDS}")
        if kind is not None and stored_kind != kind:
            raise _fail(source, "kind", f"is {stored_kind!r}; the caller needs {kind!r} data")
        try:
            metadata = json.loads(f.attrs.get("metadata", ""))
        except (json.JSONDecodeError, TypeError) as exc:
            raise _fail(source, "metadata", f"is not valid JSON ({exc})") from exc
        arrays = {
            "frames": _read(f, source, "frames"),
            "frame_pose": _read(f, source, f"{EVAL_GROUP}/frame_pose"),
        }
        for name in ("src", "dst", "commands", "executed", "sequence", "step"):
            arrays[name] = _read(f, source, f"patterns/{name}")
        rgb = _read(f, source, "rgb") if "rgb" in f else None
        stored_hash = _attr(f, "content_hash")
    try:
        ds = Dataset(**arrays, metadata=metadata, rgb=rgb)
    except DatasetError as exc:
        raise DatasetError(str(exc).replace(_MEMORY, source, 1)) from None
    if ds.kind != stored_kind:
        raise _fail(source, "kind", f"is {stored_kind!r} but 'frames' has shape {ds.frames.shape}")
    digest = content_hash(ds)
    if stored_hash != digest:
        raise _fail(
            source,
            "content_hash",
            f"is {str(stored_hash)[:12]}… but the arrays hash to {digest[:12]}…; the file was "
            "modified or corrupted",
        )
    return ds


def new_metadata(protocol: str, seed: int | None, **extra: Any) -> dict[str, Any]:
    """Return a metadata dict with the required keys (``library_version`` filled in)."""
    return {"protocol": protocol, "seed": seed, "library_version": __version__, **extra}
