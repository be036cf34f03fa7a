"""Model directories: ``*.safetensors`` weights plus a ``manifest.json`` (docs/INTERFACES.md).

Nothing is unpickled. Loading checks the manifest's format version, model kind and schema
(:mod:`anticipation.models._manifest`, ``weights_sha256`` mandatory) before reading tensors, then
the checksum, the tensor names, shapes and dtypes against the manifest, the tensors the kind
needs and that all values are finite, so that a mismatched, corrupted or tampered directory is
refused with a message that names the file and the field.
"""

from __future__ import annotations

import hashlib
import json
import os
import reprlib
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

from anticipation import __version__
from anticipation._atomic import atomic_dir, write_text_atomic
from anticipation._json import jsonable as _jsonable
from anticipation.errors import ModelFileError
from anticipation.models._manifest import check_manifest, missing_tensors

FORMAT_VERSION = 1
MANIFEST = "manifest.json"
WEIGHTS = "weights.safetensors"
_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = 60


def _short(value: Any) -> str:
    """``repr(value)`` shortened for messages (:mod:`reprlib`)."""
    return _REPR.repr(value)


def save_model_dir(
    path: str | os.PathLike,
    kind: str,
    tensors: dict[str, torch.Tensor | np.ndarray],
    hyperparameters: dict[str, Any],
    *,
    seed: int | None = None,
    data_hash: str | None = None,
    extra: dict[str, Any] | None = None,
    data: dict[str, str] | None = None,
) -> Path:
    """Write a model directory atomically.

    Args:
        path: directory to create (replaced atomically if it exists).
        kind: model kind, e.g. ``"pixel_mlp"``, ``"patch_denoiser"``, ``"sector_mlp"``, ``"ctrnn"``.
        tensors: name -> array; stored as contiguous CPU tensors in ``weights.safetensors``.
        hyperparameters: the estimator's constructor arguments (JSON-serialisable).
        seed: the seed the model was trained with.
        data_hash: content hash of the training dataset.
        extra: further JSON metadata (training losses, normalisation, ...).
        data: the dataset file the model was trained from, as :func:`training_data` gives it
            (manifest field ``data``; left out when ``None``).
    """
    tens = {
        k: (torch.from_numpy(np.ascontiguousarray(v)) if isinstance(v, np.ndarray) else v)
        .detach()
        .cpu()
        .contiguous()
        for k, v in tensors.items()
    }
    manifest = {
        "format_version": FORMAT_VERSION,
        "kind": kind,
        "library_version": __version__,
        "hyperparameters": _jsonable(hyperparameters),
        "seed": seed,
        "data_hash": data_hash,
        "tensors": {k: {"shape": list(v.shape), "dtype": str(v.dtype)} for k, v in tens.items()},
        "extra": _jsonable(extra or {}),
    }
    if data is not None:
        manifest["data"] = dict(data)
    with atomic_dir(path) as tmp:
        save_file(tens, str(tmp / WEIGHTS))
        digest = hashlib.sha256((tmp / WEIGHTS).read_bytes()).hexdigest()
        manifest["weights_sha256"] = digest
        (tmp / MANIFEST).write_text(json.dumps(manifest, indent=2, sort_keys=True), "utf-8")
    return Path(path)


def training_data(
    file: str | os.PathLike,
    *,
    content_hash: str | None = None,
    file_sha256: str | None = None,
) -> dict[str, str]:
    """The manifest's ``data`` field: which file a model was trained from.

    Args:
        file: the training file; its name (not the directory) is recorded.
        content_hash: the dataset's ``content_hash`` (the root attribute of an
            ``anticipation-dataset`` file; ``Dataset.content_hash``).
        file_sha256: the sha256 of the file's bytes, for training files without a content hash
            (P3's head recordings).

    Returns:
        ``{"file": NAME, "content_hash": ...}`` and/or ``"file_sha256"``.
    """
    out = {"file": Path(file).name}
    if content_hash is not None:
        out["content_hash"] = content_hash
    if file_sha256 is not None:
        out["file_sha256"] = file_sha256
    if len(out) == 1:
        raise ValueError("training_data: give content_hash or file_sha256")
    return out


def file_sha256(path: str | os.PathLike) -> str:
    """The sha256 (hex) of a file's bytes, read in blocks (:func:`training_data`'s ``file_sha256``).

    Raises:
        ModelFileError: the file cannot be read.
    """
    return _sha256_of(Path(path))


def record_training_data(model_dir: str | os.PathLike, data: dict[str, str]) -> Path:
    """Name the training file in the ``data`` field of a saved model's manifest.

    For models whose class writes the directory (``model.save(out)``): the commands and
    pipelines that train a model from a dataset file call this right after saving, so the
    model can be traced to its file (``data.content_hash`` equals the dataset's root attribute
    ``content_hash``). The manifest is replaced atomically; the weights are not touched.

    Args:
        model_dir: a model directory written by :func:`save_model_dir`.
        data: the field, from :func:`training_data`.

    Returns:
        ``model_dir``.

    Raises:
        ModelFileError: the directory's manifest is missing or invalid, or ``data`` is not a
            valid ``data`` field.
    """
    path = Path(model_dir)
    man_path, manifest = _read_manifest(path)
    check_manifest(manifest, man_path)
    manifest["data"] = dict(data)
    check_manifest(manifest, man_path)
    write_text_atomic(man_path, json.dumps(manifest, indent=2, sort_keys=True))
    return path


MAX_MANIFEST_BYTES = 64 << 20
"""Largest ``manifest.json`` read (bytes); a real one is a few kB (training history included)."""
_HASH_BLOCK = 1 << 20


def _read_bytes_of(path: Path, limit: int | None = None) -> bytes:
    """The bytes of ``path`` (at most ``limit``), any OS error a :class:`ModelFileError`."""
    try:
        with open(path, "rb") as fh:
            data = fh.read() if limit is None else fh.read(limit + 1)
    except OSError as exc:
        raise ModelFileError(f"{path}: cannot be read ({type(exc).__name__}: {exc})") from None
    if limit is not None and len(data) > limit:
        raise ModelFileError(f"{path}: larger than {limit} bytes; not a model manifest")
    return data


def _sha256_of(path: Path) -> str:
    h = hashlib.sha256()
    try:
        with open(path, "rb") as fh:
            while block := fh.read(_HASH_BLOCK):
                h.update(block)
    except OSError as exc:
        raise ModelFileError(f"{path}: cannot be read ({type(exc).__name__}: {exc})") from None
    return h.hexdigest()


def _read_manifest(path: Path) -> tuple[Path, Any]:
    """``(manifest path, parsed JSON)`` of model directory ``path``."""
    man_path = path / MANIFEST
    if path.exists() and not path.is_dir():
        raise ModelFileError(f"{path}: is a file; expected a model directory")
    if not man_path.is_file():
        raise ModelFileError(f"{man_path}: no manifest; is {path} a model directory?")
    raw = _read_bytes_of(man_path, MAX_MANIFEST_BYTES)
    try:
        return man_path, json.loads(raw.decode("utf-8"))
    except RecursionError:
        raise ModelFileError(f"{man_path}: JSON nested too deeply") from None
    except (ValueError, UnicodeDecodeError) as exc:
        raise ModelFileError(f"{man_path}: not valid JSON ({str(exc)[:200]})") from None


def load_model_dir(
    path: str | os.PathLike, kind: str
) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    """Read a model directory written by :func:`save_model_dir`.

    The directory is treated as untrusted: the manifest is checked against its schema
    (:func:`~anticipation.models._manifest.check_manifest`: field types, the mandatory
    ``weights_sha256``, the ``extra`` fields of the kind), the weights' checksum must match, the
    tensors must be the ones the manifest declares (names, shapes, dtypes) and the ones the kind
    needs, and every floating-point tensor must be finite.

    Args:
        path: the model directory.
        kind: the model kind the caller expects.

    Returns:
        ``(tensors, manifest)``.

    Raises:
        ModelFileError: missing or unreadable files, unreadable JSON, a manifest field of the
            wrong type or missing, wrong format version or kind, a weights file whose checksum,
            names, shapes or dtypes disagree with the manifest, a tensor the kind needs that is
            missing, or NaN/Inf values.
    """
    path = Path(path)
    man_path, manifest = _read_manifest(path)
    w_path = path / WEIGHTS
    if isinstance(manifest, dict):
        version = manifest.get("format_version")
        if version != FORMAT_VERSION or isinstance(version, bool):
            raise ModelFileError(
                f"{man_path}: field 'format_version' is {str(version)[:40]!r}; this library "
                f"reads {FORMAT_VERSION}"
            )
        if manifest.get("kind") != kind:
            raise ModelFileError(
                f"{man_path}: field 'kind' is {str(manifest.get('kind'))[:40]!r}, expected {kind!r}"
            )
    check_manifest(manifest, man_path)
    if not w_path.is_file():
        raise ModelFileError(f"{w_path}: weights file missing")
    digest = _sha256_of(w_path)
    if manifest["weights_sha256"] != digest:
        raise ModelFileError(
            f"{w_path}: checksum {digest[:12]}… does not match field 'weights_sha256' of "
            f"{man_path}; the file is corrupted or was replaced"
        )
    try:
        tensors = load_file(str(w_path))
    except (SafetensorError, OSError, ValueError, TypeError, RuntimeError, MemoryError) as exc:
        raise ModelFileError(
            f"{w_path}: not a readable safetensors file ({type(exc).__name__}: {str(exc)[:200]})"
        ) from None
    declared = manifest["tensors"]
    if set(declared) != set(tensors):
        raise ModelFileError(
            f"{w_path}: tensors {_short(sorted(tensors))} do not match field 'tensors' of the "
            f"manifest {_short(sorted(declared))}"
        )
    missing = missing_tensors(kind, set(tensors))
    if missing:
        raise ModelFileError(
            f"{w_path}: tensor(s) {_short(missing)} missing; a {kind!r} model needs them"
        )
    for name, spec in declared.items():
        t = tensors[name]
        if list(t.shape) != spec["shape"] or str(t.dtype) != spec["dtype"]:
            raise ModelFileError(
                f"{w_path}: tensor {name!r} is {str(t.dtype)} {list(t.shape)}, manifest "
                f"says {_short(spec['dtype'])} {_short(spec['shape'])}"
            )
        if t.is_floating_point() and not bool(torch.isfinite(t).all()):
            bad = int((~torch.isfinite(t)).sum())
            raise ModelFileError(
                f"{w_path}: tensor {name!r} holds {bad} NaN or Inf value(s); allowed: finite "
                "values only (the model diverged or the file was tampered with)"
            )
    return tensors, manifest


def manifest_kind(path: str | os.PathLike) -> str:
    """The ``kind`` field of a model directory's manifest (to pick the class that loads it).

    Raises:
        ModelFileError: no manifest, unreadable JSON, or no string ``kind`` field.
    """
    man_path, manifest = _read_manifest(Path(path))
    kind = manifest.get("kind") if isinstance(manifest, dict) else None
    if not isinstance(kind, str):
        raise ModelFileError(f"{man_path}: field 'kind' is missing or not a string")
    return kind


def optional_model_dir(root: str | os.PathLike, name: str) -> Path | None:
    """The sub-directory ``root/name`` if it exists, ``None`` if it does not.

    For optional parts of a model directory (P1's ``denoiser/``): a part that exists but is
    not a directory (a file, a dangling link) is refused instead of silently ignored.

    Raises:
        ModelFileError: ``root/name`` exists but is not a directory.
    """
    sub = Path(root) / name
    if sub.is_dir():
        return sub
    if sub.exists() or sub.is_symlink():
        raise ModelFileError(
            f"{sub}: expected a model directory ({MANIFEST} + {WEIGHTS}), found a "
            f"{'dangling link' if not sub.exists() else 'file'}; remove it or put the "
            f"'{name}' model directory there"
        )
    return None
