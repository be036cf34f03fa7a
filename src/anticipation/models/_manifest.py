"""The schema of a model directory's ``manifest.json`` and the tensors each model kind needs.

A model directory may come from anywhere, so :func:`~anticipation.models.io.load_model_dir`
checks its manifest against :func:`check_manifest` before anything else reads it: every field
with its type (a wrong type is a :class:`ModelFileError` naming the field and the expected type,
never an ``AttributeError`` in a loader), ``weights_sha256`` mandatory (deleting it must not turn
the integrity check off), and for each known kind the fields of ``extra`` its loader reads and
the tensors it needs (:data:`REQUIRED_TENSORS`; a missing one is named, never a ``KeyError``).
"""

from __future__ import annotations

import re
import reprlib
from pathlib import Path
from typing import Any

from anticipation.errors import ModelFileError

_short = reprlib.Repr()
_short.maxstring = _short.maxother = 60
_short.maxlist = _short.maxdict = 6
_short.maxlevel = 2

SHA256 = re.compile(r"[0-9a-f]{64}")

_INT = (int,)
_NUM = (int, float)
_NAMES = {int: "an int", float: "a float", str: "a str", dict: "an object", list: "a list",
          bool: "a bool", type(None): "null"}  # fmt: skip


def _type_ok(value: Any, types: tuple[type, ...]) -> bool:
    if isinstance(value, bool):
        return bool in types
    return isinstance(value, types)


def _expect(where: Path, name: str, value: Any, types: tuple[type, ...]) -> None:
    if not _type_ok(value, types):
        want = " or ".join(_NAMES.get(t, t.__name__) for t in types)
        got = _NAMES.get(type(value), type(value).__name__)
        raise ModelFileError(
            f"{where}: field {name!r} is {got} ({_short.repr(value)}); expected {want}"
        )


TOP_LEVEL: dict[str, tuple[type, ...]] = {
    "format_version": _INT,
    "kind": (str,),
    "library_version": (str,),
    "weights_sha256": (str,),
    "hyperparameters": (dict,),
    "seed": (int, type(None)),
    "data_hash": (str, type(None)),
    "tensors": (dict,),
    "extra": (dict,),
}
"""Every manifest field (all mandatory) -> allowed JSON types."""

DATA_FIELDS = ("file", "content_hash", "file_sha256")
"""Keys of the optional ``data`` field (the training file: its name, the dataset's
``content_hash`` and/or the sha256 of its bytes); ``file`` and one hash are mandatory."""

HISTORY: dict[str, tuple[type, ...]] = {
    "train_loss": (list,),
    "held_out_epochs": (list,),
    "held_out_loss": (list,),
    "best_epoch": _INT,
    "stopped_early": (bool,),
}
"""Fields of a ``TrainingHistory`` stored in ``extra.history``."""

EXTRA: dict[str, dict[str, tuple[type, ...]]] = {
    "pixel_mlp": {"history": (dict, type(None))},
    "transport": {"history": (dict, type(None))},
    "sector_mlp": {"n_patterns": _INT},
    "ctrnn": {"n_io": _INT, "final_loss": (int, float, type(None))},
    "patch_denoiser": {"units": (list,)},
    "rprop_checkpoint": {"epoch": _INT, "best_loss": (int, float, type(None)), "history": (dict,)},
}
"""Kind -> the ``extra`` fields its loader reads -> allowed JSON types (mandatory unless in
:data:`OPTIONAL_EXTRA`)."""
OPTIONAL_EXTRA = {("pixel_mlp", "history"), ("transport", "history")}
"""``(kind, field)`` of ``extra`` that may be absent (a model saved before it was fitted)."""

REQUIRED_TENSORS: dict[str, tuple[str, ...]] = {
    "pixel_mlp": ("active", "constant", "weights_in", "bias_in", "weights_out", "bias_out"),
    "transport": ("active", "constant", "logits", "appearance", "reaction"),
    "sector_mlp": (
        "w1",
        "b1",
        "w2",
        "b2",
        "in_mean",
        "in_std",
        "out_mean",
        "out_std",
        "sensor_min",
        "sensor_max",
        "loss_curve",
    ),  # fmt: skip
    "ctrnn": ("weights", "bias", "initial_context", "first_samples", "loss_curve"),
    "patch_denoiser": ("background", "n_train"),
}
"""Kind -> tensors its loader reads (the patch denoiser's per-tile tensors follow ``units``)."""

_CHECKPOINT_GROUPS = ("param", "best", "rprop.delta", "rprop.prev_grad", "rprop.prev_update")


def _checkpoint_tensors(names: set[str]) -> list[str]:
    """Missing tensors of an RPROP checkpoint: each parameter ``i`` needs all five groups."""
    count = sum(1 for n in names if re.fullmatch(r"param\.\d+", n))
    return [f"{g}.{i}" for i in range(count) for g in _CHECKPOINT_GROUPS if f"{g}.{i}" not in names]


def _list_of(where: Path, name: str, value: list, types: tuple[type, ...]) -> None:
    for i, item in enumerate(value):
        _expect(where, f"{name}[{i}]", item, types)


def check_manifest(manifest: Any, where: Path) -> None:
    """Check the manifest's fields and types (kind-specific ``extra`` fields included).

    Args:
        manifest: the parsed ``manifest.json``.
        where: its path, for messages.

    Raises:
        ModelFileError: naming the field and the expected type.
    """
    if not isinstance(manifest, dict):
        raise ModelFileError(f"{where}: expected a JSON object at top level")
    for name, types in TOP_LEVEL.items():
        if name not in manifest:
            why = (
                "; it is mandatory: the sha256 of weights.safetensors, without which a corrupted "
                "or replaced weights file would go unnoticed"
                if name == "weights_sha256"
                else "; it is mandatory"
            )
            raise ModelFileError(f"{where}: field {name!r} is missing{why}")
        _expect(where, name, manifest[name], types)
    if "data" in manifest:
        _check_data(manifest["data"], where)
    if not SHA256.fullmatch(manifest["weights_sha256"]):
        raise ModelFileError(
            f"{where}: field 'weights_sha256' is {_short.repr(manifest['weights_sha256'])}; "
            "expected 64 lowercase hex digits"
        )
    for tname, spec in manifest["tensors"].items():
        at = f"tensors.{tname}"
        _expect(where, at, spec, (dict,))
        for key, types in (("shape", (list,)), ("dtype", (str,))):
            if key not in spec:
                raise ModelFileError(f"{where}: field '{at}.{key}' is missing; it is mandatory")
            _expect(where, f"{at}.{key}", spec[key], types)
        _list_of(where, f"{at}.shape", spec["shape"], _INT)
        if any(d < 0 for d in spec["shape"]):
            raise ModelFileError(f"{where}: field '{at}.shape' has a negative size")
    extra = manifest["extra"]
    for name, types in EXTRA.get(manifest["kind"], {}).items():
        if name not in extra:
            if (manifest["kind"], name) in OPTIONAL_EXTRA:
                continue
            raise ModelFileError(f"{where}: field 'extra.{name}' is missing; it is mandatory")
        _expect(where, f"extra.{name}", extra[name], types)
    history = extra.get("history") if manifest["kind"] in EXTRA else None
    if isinstance(history, dict):
        for name, types in HISTORY.items():
            if name not in history:
                raise ModelFileError(f"{where}: field 'extra.history.{name}' is missing")
            _expect(where, f"extra.history.{name}", history[name], types)
        _list_of(where, "extra.history.train_loss", history["train_loss"], _NUM)
        _list_of(where, "extra.history.held_out_loss", history["held_out_loss"], _NUM)
        _list_of(where, "extra.history.held_out_epochs", history["held_out_epochs"], _INT)
    if manifest["kind"] == "patch_denoiser":
        _list_of(where, "extra.units", extra["units"], _INT)
    if manifest["kind"] == "ctrnn" and extra["n_io"] < 0:
        raise ModelFileError(f"{where}: field 'extra.n_io' is {extra['n_io']}; allowed: >= 0")


def _check_data(data: Any, where: Path) -> None:
    """Check the optional ``data`` field (:data:`DATA_FIELDS`)."""
    _expect(where, "data", data, (dict,))
    unknown = sorted(set(data) - set(DATA_FIELDS))
    if unknown:
        raise ModelFileError(
            f"{where}: field 'data' has unknown key(s) {_short.repr(unknown)}; allowed: "
            f"{list(DATA_FIELDS)}"
        )
    if "file" not in data:
        raise ModelFileError(f"{where}: field 'data.file' is missing; it is mandatory")
    _expect(where, "data.file", data["file"], (str,))
    hashes = [key for key in DATA_FIELDS[1:] if key in data]
    if not hashes:
        raise ModelFileError(
            f"{where}: field 'data' names no hash; expected 'content_hash' or 'file_sha256'"
        )
    for key in hashes:
        _expect(where, f"data.{key}", data[key], (str,))
        if not SHA256.fullmatch(data[key]):
            raise ModelFileError(
                f"{where}: field 'data.{key}' is {_short.repr(data[key])}; expected 64 "
                "lowercase hex digits"
            )


def missing_tensors(kind: str, names: set[str]) -> list[str]:
    """The tensors a model of ``kind`` needs that are not among ``names`` (sorted)."""
    if kind == "rprop_checkpoint":
        return _checkpoint_tensors(names)
    return sorted(set(REQUIRED_TENSORS.get(kind, ())) - names)
