"""The base of P1's per-experiment configs: an :class:`ExperimentConfig` that knows its scale.

Every P1 experiment declares its sizes and protocol parameters as a frozen subclass of
:class:`P1Config` with one ``PER_SCALE`` entry per scale (see
:mod:`anticipation.experiments.config`); ``run(ctx)`` is ``cfg = XConfig.for_scale(ctx.scale)``
followed by ``measure``, ``figures`` and ``result``. The config also records the scale it was
made for, so that ``result`` (which sees no run context) can name it in the report's notes.
"""

from __future__ import annotations

import dataclasses
from typing import Self

from anticipation.experiments.config import ExperimentConfig


@dataclasses.dataclass(frozen=True)
class P1Config(ExperimentConfig):
    """A P1 experiment's config; ``scale`` is the scale :meth:`for_scale` made it for."""

    scale: str = "quick"

    @classmethod
    def for_scale(cls, scale: str) -> Self:
        """The config of ``scale`` (one of :data:`anticipation.scales.SCALES`), naming it."""
        return dataclasses.replace(super().for_scale(scale), scale=scale)
