"""The estimator contract shared by everything that is fitted (see ``STYLE.md``).

* ``__init__`` only stores explicit keyword hyperparameters, unchanged.
* Each class declares ``_parameter_constraints``: one table mapping every constructor argument
  to its allowed values; ``fit`` calls :meth:`Estimator._validate_params` first.
* Learned state ends in ``_``; methods that need it call :meth:`Estimator._check_is_fitted`.
* scikit-learn's protocol: :meth:`~Estimator.get_params` (``deep=True``),
  :meth:`~Estimator.set_params` (``name__sub`` for nested estimators) and
  ``__sklearn_tags__``, so ``sklearn.base.clone``, ``GridSearchCV`` and the other
  model-selection tools take these estimators as they are (scikit-learn itself stays optional:
  it is imported only when it asks for the tags). Estimators with a meaningful goodness of fit
  also define ``score(x, y=None)`` (higher is better), e.g. the mixture's mean log-likelihood.

Constraints are small objects with ``__contains__`` and a readable ``__str__`` so that the one
message format reads: "The 'tol' parameter of X must be a float in [0, inf). Got -1 instead."
"""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any, ClassVar, TypeVar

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


def check_value(owner: str, name: str, value: Any, allowed: list) -> None:
    """Raise unless ``value`` lies in one of the constraints ``allowed`` (the one message form).

    Shared by the estimators' parameters and the experiments' configs
    (:class:`~anticipation.experiments.config.ExperimentConfig`).

    Raises:
        ConfigError: "The 'tol' parameter of X must be a float in [0, inf). Got -1 instead."
    """
    if not any(value in c for c in allowed):
        desc = " or ".join(str(c) for c in allowed)
        raise ConfigError(
            f"The {name!r} parameter of {owner} must be {desc}. Got {value!r} instead."
        )


_E = TypeVar("_E", bound="Estimator")


class Estimator:
    """Base class of fitted objects: parameter validation, fitted check, scikit-learn's protocol.

    Example:
        >>> from anticipation.denoise.neural_gas import NeuralGas
        >>> ng = NeuralGas(n_units=3).set_params(n_units=4, seed=1)
        >>> ng.get_params()["n_units"], ng.get_params()["seed"]
        (4, 1)
    """

    _parameter_constraints: ClassVar[dict[str, list]] = {}

    @classmethod
    def _param_names(cls) -> list[str]:
        sig = inspect.signature(cls.__init__)
        return [p for p in sig.parameters if p != "self"]

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """Return the constructor arguments as stored by ``__init__`` (scikit-learn's contract).

        Args:
            deep: also return the parameters of arguments that are estimators themselves, as
                ``"name__parameter"``.
        """
        out: dict[str, Any] = {}
        for name in self._param_names():
            value = getattr(self, name)
            if deep and hasattr(value, "get_params") and not isinstance(value, type):
                out.update((f"{name}__{k}", v) for k, v in value.get_params().items())
            out[name] = value
        return out

    def set_params(self: _E, **params: Any) -> _E:
        """Set constructor arguments (``name__parameter`` for nested estimators); return ``self``.

        Values are checked by the next :meth:`fit`, as scikit-learn does.

        Raises:
            ConfigError: a name that is not a constructor argument (a ``ValueError``, as in
                scikit-learn).
        """
        if not params:
            return self
        valid = self._param_names()
        nested: dict[str, dict[str, Any]] = {}
        for key, value in params.items():
            name, delim, sub = key.partition("__")
            if name not in valid:
                raise ConfigError(
                    f"Invalid parameter {name!r} for estimator {type(self).__name__}. Valid "
                    f"parameters are: {sorted(valid)!r}."
                )
            if delim:
                nested.setdefault(name, {})[sub] = value
            else:
                setattr(self, name, value)
        for name, sub_params in nested.items():
            getattr(self, name).set_params(**sub_params)
        return self

    def __sklearn_tags__(self) -> Any:
        """scikit-learn's estimator tags: an unsupervised estimator of 2-D arrays.

        Called by scikit-learn (>= 1.6) only, so the import never makes it a dependency.
        """
        from sklearn.utils import Tags, TargetTags

        return Tags(estimator_type=None, target_tags=TargetTags(required=False))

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
            check_value(type(self).__name__, name, getattr(self, name), allowed)

    def _check_is_fitted(self) -> None:
        """Raise :class:`NotFittedError` unless some learned attribute (``name_``) exists."""
        if not any(k.endswith("_") and not k.startswith("__") for k in vars(self)):
            raise NotFittedError(
                f"This {type(self).__name__} instance is not fitted yet. Call 'fit' with "
                "appropriate arguments before using this estimator."
            )

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params(deep=False).items())
        return f"{type(self).__name__}({args})"
