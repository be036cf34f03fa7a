"""Conversion of metadata (hyperparameters, protocol parameters) to JSON-able values."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def jsonable(value: Any) -> Any:
    """Return ``value`` with numpy scalars/arrays, tuples and paths turned into JSON types.

    Dicts get string keys; objects JSON cannot hold are written as their ``repr`` so that
    metadata always serialises (it documents a run, it is never executed).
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
    return repr(value)
