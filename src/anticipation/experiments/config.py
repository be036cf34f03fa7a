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
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar, Self

from anticipation.errors import ConfigError
from anticipation.scales import SCALES


@dataclasses.dataclass(frozen=True)
class ExperimentConfig:
    """Base of the frozen per-experiment configs; subclasses add fields and ``PER_SCALE``.

    ``PER_SCALE`` maps every scale of :data:`anticipation.scales.SCALES` to the keyword
    arguments of that scale's config (fields not given take their defaults).
    """

    PER_SCALE: ClassVar[dict[str, dict[str, Any]]] = {}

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
