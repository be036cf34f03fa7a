"""act.pass's tactile stage: the learned policy's experience among brick arrangements.

:func:`tactile_examples_path` builds (once per scale and seed, cached through ``ctx.artifact``)
the labelled examples of a tactile exploration (``act.tactile.explore_arrangements``) among the
arrangements of ``world.validation.tactile_arenas`` (seed 7601, six per family: 48
arrangements, ten episodes each, about 4 000 labelled views). The sizes were chosen on the
validation set-ups (seed 7101): of 3 × 6, 3 × 20, 6 × 10 and 12 × 5 arrangements per family ×
episodes, 6 × 10 drove the most validation passages without a collision, in two exploration
streams (docs/results/act.md, "the learned policy"); the same sizes serve every scale but tiny.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from anticipation.experiments.base import RunContext, StageTask

STAGE_VERSION = 1
FILE = "tactile-examples.npz"
TACTILE_SIZES: dict[str, dict[str, int]] = {
    "tiny": {"per_kind": 1, "episodes": 2, "max_commands": 12},
    "quick": {"per_kind": 6, "episodes": 10, "max_commands": 30},
    "paper": {"per_kind": 6, "episodes": 10, "max_commands": 30},
}
"""Arrangements per family, episodes per arrangement and commands per episode, per scale."""


def tactile_examples_path(ctx: RunContext) -> Path:
    """The labelled tactile examples (``act.tactile.save_examples``) of this scale and seed."""
    sizes = TACTILE_SIZES[ctx.scale]

    def build(tmp: Path) -> None:
        import numpy as np

        from anticipation.act import tactile
        from anticipation.world.validation import tactile_arenas

        scenes = tactile_arenas(per_kind=sizes["per_kind"])
        recordings = tactile.explore_arrangements(
            scenes,
            np.random.default_rng(ctx.seed_for("act.tactile")),
            episodes=sizes["episodes"],
            max_commands=sizes["max_commands"],
            progress=getattr(ctx, "progress", None) is not False,
        )
        tactile.save_examples(tmp / FILE, *tactile.recordings_examples(recordings))

    params: dict[str, Any] = {"scale": ctx.scale, "v": STAGE_VERSION, **sizes}
    return ctx.artifact("act-tactile", params, build) / FILE


def tactile_stage() -> StageTask:
    """The tactile exploration as a stage the driver builds ahead (reads no other stage)."""
    return StageTask(tactile_examples_path)


def pass_stages(ctx: RunContext) -> list[StageTask]:
    """act.pass's stages: P1's trainings of this scale and the tactile exploration."""
    from anticipation.experiments.p1 import _stages as S

    return [*S.training_stages(ctx), tactile_stage()]
