"""Conversion of metadata (hyperparameters, protocol parameters) to JSON-able values."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np


def jsonable(value: Any) -> Any:
    """Return ``value`` with numpy scalars/arrays, tuples and paths turned into JSON types.

    Dicts get string keys; dataclass instances (a camera's body boxes, ...) become dicts of
    their fields, so tools read them as structured JSON; other objects JSON cannot hold are
    written as their ``repr`` so that metadata always serialises (it documents a run, it is
    never executed).
    """
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, float | int | str | bool) or value is None:
        return value
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    return repr(value)
