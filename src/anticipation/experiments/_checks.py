"""The option checks of the experiments layer, all in the library's one message form.

:func:`config_error` builds the :class:`~anticipation.errors.ConfigError` for a bad option
(``<where>: <field> <value!r>; allowed: <range>``); :func:`check_scale`, :func:`check_seed` and
:func:`check_flag` check the options every run has. They are public in
:mod:`anticipation.experiments.context` (and :mod:`anticipation.experiments.base`).
"""

from __future__ import annotations

import numbers
from typing import Any

from anticipation.errors import ConfigError
from anticipation.scales import SCALES

__all__ = ["check_flag", "check_scale", "check_seed", "config_error"]


def config_error(where: str, field: str, value: Any, allowed: str) -> ConfigError:
    """The :class:`ConfigError` for a bad option, in the library's one message form.

    The form is ``<where>: <field> <value!r>; allowed: <range>``, as in
    :meth:`anticipation.experiments.config.ExperimentConfig.for_scale`, so that every message
    names the place, the field, the bad value and what is allowed.

    Example:
        >>> str(config_error("reproduce", "seed", -1, "an integer >= 0"))
        'reproduce: seed -1; allowed: an integer >= 0'
    """
    return ConfigError(f"{where}: {field} {value!r}; allowed: {allowed}")


def check_scale(where: str, scale: Any) -> str:
    """Return ``scale`` if it is one of :data:`anticipation.scales.SCALES`, else raise."""
    if not isinstance(scale, str) or scale not in SCALES:
        raise config_error(where, "scale", scale, f"one of {SCALES}")
    return scale


def check_seed(where: str, seed: Any) -> int:
    """Return ``seed`` as an ``int`` if it is an integer >= 0 (numpy integers too), else raise.

    ``bool`` is refused: ``True`` as a seed is a mistake, not the seed 1.
    """
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise config_error(where, "seed", seed, "an integer >= 0")
    return int(seed)


def check_flag(where: str, field: str, value: Any, *, optional: bool = False) -> bool | None:
    """Return ``value`` if it is a ``bool`` (or ``None`` when ``optional``), else raise."""
    if isinstance(value, bool) or (optional and value is None):
        return value
    raise config_error(where, field, value, "None, True or False" if optional else "True or False")
