"""Per-experiment configuration: one frozen record of sizes and protocol parameters per scale.

An experiment module declares what it may vary as a frozen dataclass derived from
:class:`ExperimentConfig` and gives the values of each scale in ``PER_SCALE``; ``run`` then
reads ``Config.for_scale(ctx.scale)`` instead of looking sizes up in module-level dicts. Its
``run`` is split into three steps that each do one thing:

- ``measure(ctx, cfg)``: everything that computes (models from ``ctx.artifact``, simulation,
  scoring) and returns the numbers;
- ``figures(ctx, cfg, measured)``: draws them (no computation a target depends on);
- ``result(cfg, measured, figures)``: the targets and the :class:`ExperimentResult`.

so that a reader finds the protocol in one place, a test can check the targets on made-up
measurements, and a figure can be redrawn without re-measuring. Configs are values (frozen,
hashable, JSON-able through :meth:`ExperimentConfig.to_json`); changing one for a variant is
``dataclasses.replace(cfg, ...)``.

Configs are validated the way the estimators' parameters are (``anticipation._estimator``):
every field has constraints (the estimator's ``Interval``, ``Options``, ``InstanceOf``), given in
``CONSTRAINTS`` or else derived from the field's annotation (``int``, ``float`` (finite),
``bool``, ``str``, ``tuple[...]``, ``X | None``), checked when a config is made (``for_scale``,
``dataclasses.replace``), with the estimators' one message form.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Any, ClassVar, Self

from anticipation._estimator import InstanceOf, Interval, Options, check_value
from anticipation.errors import ConfigError
from anticipation.scales import SCALES


@dataclasses.dataclass(frozen=True)
class TupleOf:
    """A tuple whose items each lie in ``items`` (any item when empty), of ``length`` if given."""

    items: tuple = ()
    length: int | None = None

    def __contains__(self, value: Any) -> bool:
        if not isinstance(value, tuple) or (self.length is not None and len(value) != self.length):
            return False
        return not self.items or all(any(v in c for c in self.items) for v in value)

    def __str__(self) -> str:
        size = f"{self.length} " if self.length is not None else ""
        inner = " or ".join(str(c) for c in self.items) if self.items else "anything"
        return f"a tuple of {size}items each {inner}"


_ANYTHING = InstanceOf((object,))


def constraints_of(annotation: Any) -> list:
    """The constraints a field's annotation implies (anything for an annotation not handled)."""
    if annotation is bool:
        return [InstanceOf((bool,))]
    if annotation is int:
        return [Interval(int, None, None)]
    if annotation is float:
        return [Interval(float, None, None)]
    if annotation is str:
        return [InstanceOf((str,))]
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin in (types.UnionType, typing.Union):
        out = []
        for arg in args:
            out += [Options((None,))] if arg is type(None) else constraints_of(arg)
        return out
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return [TupleOf(tuple(constraints_of(args[0])))]
        if args and Ellipsis not in args:
            inner = tuple(c for a in args for c in constraints_of(a))
            return [TupleOf(inner, len(args))]
        return [TupleOf()]
    return [_ANYTHING]


@dataclasses.dataclass(frozen=True)
class ExperimentConfig:
    """Base of the frozen per-experiment configs; subclasses add fields and ``PER_SCALE``.

    ``PER_SCALE`` maps every scale of :data:`anticipation.scales.SCALES` to the keyword
    arguments of that scale's config (fields not given take their defaults).
    """

    PER_SCALE: ClassVar[dict[str, dict[str, Any]]] = {}
    CONSTRAINTS: ClassVar[dict[str, list]] = {}
    """Constraints of fields whose annotation says too little (e.g. a range); the rest derive."""

    def __post_init__(self) -> None:
        for name, allowed in self.field_constraints().items():
            check_value(type(self).__name__, name, getattr(self, name), allowed)

    @classmethod
    def field_constraints(cls) -> dict[str, list]:
        """Every field's constraints: ``CONSTRAINTS``, else its annotation's."""
        hints = typing.get_type_hints(cls)
        return {
            f.name: cls.CONSTRAINTS.get(f.name) or constraints_of(hints[f.name])
            for f in dataclasses.fields(cls)
            if f.init
        }

    @classmethod
    def for_scale(cls, scale: str) -> Self:
        """The config of ``scale`` (one of :data:`anticipation.scales.SCALES`)."""
        if scale not in SCALES:
            raise ConfigError(f"{cls.__name__}: scale {scale!r}; allowed: one of {SCALES}")
        if scale not in cls.PER_SCALE:
            raise ConfigError(
                f"{cls.__name__}.PER_SCALE has no entry for scale {scale!r} "
                f"(it defines {sorted(cls.PER_SCALE)})"
            )
        return cls(**cls.PER_SCALE[scale])

    def to_json(self) -> dict[str, Any]:
        """The fields as a JSON-able dict (tuples become lists)."""
        return {
            f.name: _jsonable(getattr(self, f.name)) for f in dataclasses.fields(self) if f.init
        }


def _jsonable(value: Any) -> Any:
    if isinstance(value, tuple | list):
        return [_jsonable(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    return value
