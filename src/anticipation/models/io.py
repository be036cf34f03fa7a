"""Model directories: ``*.safetensors`` weights plus a ``manifest.json`` (DESIGN.md).

Nothing is unpickled. Loading checks the manifest's format version and model kind before reading
tensors, and checks tensor names and shapes against the manifest, so that a mismatched or
corrupted directory is refused with a message that names the file and the field.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

from anticipation import __version__
from anticipation._atomic import atomic_dir
from anticipation._json import jsonable as _jsonable
from anticipation.errors import ModelFileError

FORMAT_VERSION = 1
MANIFEST = "manifest.json"
WEIGHTS = "weights.safetensors"


def save_model_dir(
    path: str | os.PathLike,
    kind: str,
    tensors: dict[str, torch.Tensor | np.ndarray],
    hyperparameters: dict[str, Any],
    *,
    seed: int | None = None,
    data_hash: str | None = None,
    extra: dict[str, Any] | None = None,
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
    with atomic_dir(path) as tmp:
        save_file(tens, str(tmp / WEIGHTS))
        digest = hashlib.sha256((tmp / WEIGHTS).read_bytes()).hexdigest()
        manifest["weights_sha256"] = digest
        (tmp / MANIFEST).write_text(json.dumps(manifest, indent=2, sort_keys=True), "utf-8")
    return Path(path)


def load_model_dir(
    path: str | os.PathLike, kind: str
) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    """Read a model directory written by :func:`save_model_dir`.

    Args:
        path: the model directory.
        kind: the model kind the caller expects.

    Returns:
        ``(tensors, manifest)``.

    Raises:
        ModelFileError: missing files, unreadable JSON, wrong format version or kind, a weights
            file whose checksum, names or shapes disagree with the manifest.
    """
    path = Path(path)
    man_path = path / MANIFEST
    w_path = path / WEIGHTS
    if not man_path.is_file():
        raise ModelFileError(f"{man_path}: no manifest; is {path} a model directory?")
    try:
        manifest = json.loads(man_path.read_text("utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ModelFileError(f"{man_path}: not valid JSON ({exc})") from exc
    if not isinstance(manifest, dict):
        raise ModelFileError(f"{man_path}: expected a JSON object at top level")
    version = manifest.get("format_version")
    if version != FORMAT_VERSION:
        raise ModelFileError(
            f"{man_path}: field 'format_version' is {version!r}; this library reads "
            f"{FORMAT_VERSION}"
        )
    if manifest.get("kind") != kind:
        raise ModelFileError(
            f"{man_path}: field 'kind' is {manifest.get('kind')!r}, expected {kind!r}"
        )
    if not w_path.is_file():
        raise ModelFileError(f"{w_path}: weights file missing")
    digest = hashlib.sha256(w_path.read_bytes()).hexdigest()
    if manifest.get("weights_sha256") not in (None, digest):
        raise ModelFileError(
            f"{w_path}: checksum {digest[:12]}… does not match field 'weights_sha256' of "
            f"{man_path}; the file is corrupted or was replaced"
        )
    try:
        tensors = load_file(str(w_path))
    except (SafetensorError, OSError, ValueError) as exc:
        raise ModelFileError(f"{w_path}: not a readable safetensors file ({exc})") from exc
    declared = manifest.get("tensors", {})
    if set(declared) != set(tensors):
        raise ModelFileError(
            f"{w_path}: tensors {sorted(tensors)} do not match field 'tensors' of the manifest "
            f"{sorted(declared)}"
        )
    for name, spec in declared.items():
        if list(tensors[name].shape) != list(spec.get("shape", [])):
            raise ModelFileError(
                f"{w_path}: tensor {name!r} has shape {list(tensors[name].shape)}, manifest "
                f"says {spec.get('shape')}"
            )
    return tensors, manifest


def manifest_kind(path: str | os.PathLike) -> str:
    """The ``kind`` field of a model directory's manifest (to pick the class that loads it).

    Raises:
        ModelFileError: no manifest, unreadable JSON, or no string ``kind`` field.
    """
    man_path = Path(path) / MANIFEST
    if not man_path.is_file():
        raise ModelFileError(f"{man_path}: no manifest; is {path} a model directory?")
    try:
        manifest = json.loads(man_path.read_text("utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ModelFileError(f"{man_path}: not valid JSON ({exc})") from exc
    kind = manifest.get("kind") if isinstance(manifest, dict) else None
    if not isinstance(kind, str):
        raise ModelFileError(f"{man_path}: field 'kind' is missing or not a string")
    return kind
