"""The estimator contract shared by everything that is fitted (see ``STYLE.md``).

* ``__init__`` only stores explicit keyword hyperparameters, unchanged.
* Each class declares ``_parameter_constraints``: one table mapping every constructor argument
  to its allowed values; ``fit`` calls :meth:`Estimator._validate_params` first.
* Learned state ends in ``_``; methods that need it call :meth:`Estimator._check_is_fitted`.

Constraints are small objects with ``__contains__`` and a readable ``__str__`` so that the one
message format reads: "The 'tol' parameter of X must be a float in [0, inf). Got -1 instead."
"""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any, ClassVar

from anticipation.errors import ConfigError, NotFittedError


@dataclass(frozen=True)
class Interval:
    """Numbers of ``kind`` (``int`` or ``float``) in a range; ``None`` bounds are open-ended.

    ``closed`` is one of ``"both"``, ``"left"``, ``"right"``, ``"neither"``.
    """

    kind: type
    low: float | None
    high: float | None
    closed: str = "both"

    def __contains__(self, value: Any) -> bool:
        if isinstance(value, bool):
            return False
        if self.kind is int and not isinstance(value, Integral):
            return False
        if self.kind is float and not isinstance(value, Real):
            return False
        if not math.isfinite(float(value)):
            return False
        lo_ok = self.low is None or (
            value >= self.low if self.closed in ("both", "left") else value > self.low
        )
        hi_ok = self.high is None or (
            value <= self.high if self.closed in ("both", "right") else value < self.high
        )
        return lo_ok and hi_ok

    def __str__(self) -> str:
        left = "[" if self.closed in ("both", "left") and self.low is not None else "("
        right = "]" if self.closed in ("both", "right") and self.high is not None else ")"
        lo = "-inf" if self.low is None else f"{self.low:g}"
        hi = "inf" if self.high is None else f"{self.high:g}"
        name = "an int" if self.kind is int else "a float"
        return f"{name} in {left}{lo}, {hi}{right}"


@dataclass(frozen=True)
class Options:
    """One of a fixed set of values."""

    values: tuple

    def __contains__(self, value: Any) -> bool:
        return value in self.values

    def __str__(self) -> str:
        return "one of " + ", ".join(repr(v) for v in self.values)


@dataclass(frozen=True)
class InstanceOf:
    """An instance of ``types`` (or ``None`` when ``allow_none``)."""

    types: tuple
    allow_none: bool = False

    def __contains__(self, value: Any) -> bool:
        return (value is None and self.allow_none) or isinstance(value, self.types)

    def __str__(self) -> str:
        names = " or ".join(t.__name__ for t in self.types)
        return f"an instance of {names}" + (" or None" if self.allow_none else "")


class Estimator:
    """Base class of fitted objects: parameter validation, fitted check, ``get_params``."""

    _parameter_constraints: ClassVar[dict[str, list]] = {}

    @classmethod
    def _param_names(cls) -> list[str]:
        sig = inspect.signature(cls.__init__)
        return [p for p in sig.parameters if p != "self"]

    def get_params(self) -> dict[str, Any]:
        """Return the constructor arguments as stored by ``__init__``."""
        return {name: getattr(self, name) for name in self._param_names()}

    def _validate_params(self) -> None:
        """Check every constructor argument against its declared constraint.

        Raises:
            ConfigError: naming the parameter, the allowed values and the given value.
        """
        for name in self._param_names():
            allowed = self._parameter_constraints.get(name)
            if allowed is None:
                raise ConfigError(
                    f"{type(self).__name__} declares no constraint for parameter {name!r}"
                )
            value = getattr(self, name)
            if not any(value in c for c in allowed):
                desc = " or ".join(str(c) for c in allowed)
                raise ConfigError(
                    f"The {name!r} parameter of {type(self).__name__} must be {desc}. "
                    f"Got {value!r} instead."
                )

    def _check_is_fitted(self) -> None:
        """Raise :class:`NotFittedError` unless some learned attribute (``name_``) exists."""
        fitted = [k for k in vars(self) if k.endswith("_") and not k.startswith("__")]
        if not fitted:
            raise NotFittedError(
                f"This {type(self).__name__} instance is not fitted yet. Call 'fit' with "
                "appropriate arguments before using this estimator."
            )

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({args})"
