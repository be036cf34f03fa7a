"""How the report writes one value: table cells, numbers to 4 significant digits, durations.

:func:`format_value` turns a JSON value into the text of a table cell; :func:`duration` writes
seconds for a reader. The names are importable from
:mod:`~anticipation.experiments.driver.report_format` too.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["MAX_CELL", "UNCLIPPED", "duration", "format_value", "is_number"]

MAX_CELL = 160
UNCLIPPED = 1_000_000
"""Targets and tables are never cut; only the collapsed raw value dumps are (at ``MAX_CELL``)."""


def format_value(value: Any, max_len: int = MAX_CELL) -> str:
    """Format a JSON value for a table cell: 4 significant digits, short lists, ``—`` for none.

    Example:
        >>> format_value(0.123456), format_value([1, 2.5, None]), format_value(None)
        ('0.1235', '[1, 2.5, —]', '—')
    """
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "true" if value else "false"
    # too long to print, or beyond str()'s 4300-digit limit (bit length: 10 ** max_len is slow)
    if isinstance(value, int) and value.bit_length() > min(max_len - 1, 4000) * 3.3219:
        value = float(value) if abs(value) < 1e300 else (math.inf if value > 0 else -math.inf)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            text = str(value)
        elif value != 0 and (abs(value) >= 1e5 or abs(value) < 1e-3):
            text = f"{value:.3e}"
        else:
            text = f"{value:.4g}"
    elif isinstance(value, str):
        text = value or '""'
    elif isinstance(value, list):
        if len(value) > 12 and all(is_number(v) for v in value):
            nums = [float(v) for v in value]
            text = (
                f"{len(value)} values, {format_value(min(nums))} … {format_value(max(nums))}, "
                f"mean {format_value(sum(nums) / len(nums))}"
            )
        else:
            text = "[" + ", ".join(format_value(v, max_len) for v in value) + "]"
    elif isinstance(value, dict):
        text = "{" + ", ".join(f"{k}: {format_value(v, max_len)}" for k, v in value.items()) + "}"
    else:
        text = str(value)
    return text if len(text) <= max_len else text[: max_len - 1] + "…"


def is_number(value: Any) -> bool:
    """Whether a JSON value is a number (``bool`` is not)."""
    return isinstance(value, int | float) and not isinstance(value, bool)


def duration(seconds: float) -> str:
    """``12.3 s``, ``4 min 05 s`` or ``1 h 02 min``."""
    if seconds < 60:
        return f"{seconds:.1f} s"
    minutes, sec = divmod(seconds, 60)
    if minutes < 60:
        return f"{int(minutes)} min {sec:02.0f} s"
    hours, minutes = divmod(minutes, 60)
    return f"{int(hours)} h {int(minutes):02d} min"
