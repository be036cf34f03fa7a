"""``--scale`` recipes of the ``train`` commands and their expected training times.

``train forward|denoiser|sector|ctrnn --scale tiny|quick|paper`` (default ``quick``, as for
``collect`` and ``reproduce``) takes its sizes from the same recipes the reproduction uses
(``anticipation.experiments.p1``, ``p2``, ``p3``, imported only when a command runs); an
explicit option (``--epochs``, ``--max-images``, ...) overrides the recipe.

Before training, a command prints its expected time: an *estimate*, the epoch count times the
cost per epoch measured at a stated reference, scaled by the amount of data. Machines differ,
and early stopping can end a training sooner.
"""

from __future__ import annotations

import sys
from typing import Any

SCALE_HELP = (
    "sizes from the reproduction's recipe: quick (default: minutes on 2 cores), paper (the "
    "papers' sizes, P1's forward model takes hours), tiny (seconds, for smoke tests; the model "
    "is useless); explicit options override it"
)

# (fixed seconds per epoch, seconds per epoch at `amount` patterns/sequences, amount, reference)
COSTS: dict[str, tuple[float, float, float, str]] = {
    "p1": (
        0.1,
        2.8,
        8498,
        "2.9 s per RPROP epoch on 8 498 patterns and 0.12-0.27 s on 240, 1 thread, shared machine",
    ),
    "transport": (0.0, 2.24, 9440, "2.24 s per epoch on 9 440 patterns, 2 threads"),
    "sector": (0.0, 4.0 / 3000, 2000, "3 000 epochs in 4 s on 2 000 patterns"),
    "ctrnn-self-motion": (0.0, 0.0185, 5, "18.5 ms per epoch on 5 sequences, 1 thread"),
    "ctrnn-object": (0.0, 0.030, 46, "30 ms per epoch on 46 sequences, 1 thread"),
}
"""Measured training cost per epoch of each model at a reference amount of data."""

DENOISER_COSTS: dict[str, tuple[float, str]] = {
    "tiny": (0.013, "3.1 s on 240 images with the tiny recipe, 1 thread, shared machine"),
    "quick": (0.034, "8.1 s on 240 images with the quick recipe, 1 thread, shared machine"),
    "paper": (0.028, "up to 4 min on about 8 500 images, paper recipe (README timings)"),
}
"""Measured seconds per training image of the patch denoiser, per recipe."""


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{max(1.0, seconds):.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def say_estimate(what: str, seconds: float, reference: str, note: str = "") -> float:
    """Print the expected time of ``what`` to stderr (labelled as an estimate); return it."""
    extra = f"; {note}" if note else ""
    print(
        f"{what}: expected about {_duration(seconds)} (an estimate from {reference}; this "
        f"machine may differ{extra})",
        file=sys.stderr,
        flush=True,
    )
    return seconds


def epoch_estimate(model: str, epochs: int, amount: float) -> tuple[float, str]:
    """``(seconds, reference)`` for ``epochs`` epochs of ``model`` on ``amount`` of data."""
    fixed, per_epoch, ref_amount, reference = COSTS[model]
    return epochs * (fixed + per_epoch * max(amount, 1.0) / ref_amount), reference


def forward_recipe(model: str, scale: str) -> dict[str, Any]:
    """The forward model keyword arguments of ``scale`` (``experiments.p1.FORWARD_RECIPES``)."""
    from anticipation.experiments.p1 import FORWARD_RECIPES

    return dict(FORWARD_RECIPES[model][scale])


def denoiser_recipe(scale: str) -> dict[str, Any]:
    """``max_images``, ``t_max_per_unit`` and ``n_iter`` of ``scale`` (``DENOISER_SIZES``)."""
    from anticipation.experiments.p1 import DENOISER_SIZES

    return dict(DENOISER_SIZES[scale])


def sector_epochs(scale: str) -> int:
    """The sector model's RPROP epochs of ``scale`` (``anticipation.experiments.p2.SIZES``)."""
    from anticipation.experiments.p2 import SIZES

    return int(SIZES[scale]["epochs"])


def ctrnn_recipe(kind: str, scale: str) -> dict[str, int]:
    """``epochs`` and recording size (``n``) of a CTRNN of ``kind`` at ``scale`` (P3 sizes)."""
    from anticipation.experiments.p3 import sizes

    sz = sizes(scale)
    if kind == "self-motion":
        return {"epochs": int(sz["sm_epochs"]), "n": int(sz["sm_samples"])}
    return {"epochs": int(sz["obj_epochs"]), "n": int(sz["obj_sequences"])}
