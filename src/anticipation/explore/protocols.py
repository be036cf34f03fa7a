"""The papers' random-exploration protocols, run in the simulated Pioneer world.

The forward models learn only from the robot's own exploration (P1 §3.1, P2 §2.2); each protocol
here is a small object whose defaults are the paper's parameters and whose :meth:`run` drives a
:class:`~anticipation.world.pioneer.PioneerWorld`, senses each image the robot takes and returns
a :class:`~anticipation.explore.dataset.Dataset`.

=============  =========  ======================================================================
protocol       paper      what it does
=============  =========  ======================================================================
``p1``         P1 §3.1    constant-velocity sequences of at most five 2 s intervals in the four
                          training arenas, velocities from :func:`p1_velocity_set`; no image at
                          the start of a sequence; zero-velocity patterns from the first image
``p2-train``   P2 §2.2    series of up to six images 2 s apart after a 1 s acceleration phase in
                          the 15-brick circle, velocities from :func:`p2_velocity_set`, near an
                          obstacle only forward or backward, otherwise balanced by favouring the
                          rarer pairs; intervals whose speed deviated > 10 mm/s are discarded
``p2-test``    P2 §2.3    series of eight intervals from standstill with a new command each
                          interval (|Δv| < 80 mm/s per wheel), the first interval discarded, the
                          obstacle reflexes of §2.3, a deviating series discarded whole
=============  =========  ======================================================================

Decisions come from the robot's own senses, never from ground truth: P1's "too close" rule
reads the retina image (:func:`~anticipation.explore.rules.retina_clearance`), P2's rules read
the ten sector distances (:func:`~anticipation.explore.rules.sector_nearest`). Ground truth is
used only (a) to put the robot down at a clear random spot at the start of each chunk, as an
experimenter would, and (b) for bookkeeping: the simulator stops the robot where it touches a
brick or the arena border (a *contact*); that interval is discarded, the sequence ends, and
the event is recorded in the metadata. After a contact the robot's bumper tells it which side
touched (front when it was driving forward, rear when backward), and the next sequence moves
away from it.

Measured wheel speeds (the dataset's ``executed``) are the world's noisy executed speeds scaled
by the share of the interval the robot actually moved (a wheel stalled at a contact reads less),
which is what P2's 10 mm/s deviation rules test.

Collection is split into chunks with their own child seeds (``SeedSequence(seed).spawn``): the
result depends only on the seed and the parameters, and an interrupted run resumes from a
checkpoint directory beside the output (``OUT.partial/``, removed on success). Each finished chunk
is checksummed when written and verified before it is reused; a truncated, zeroed or otherwise
damaged chunk is collected again (:mod:`anticipation.explore._checkpoints`), so the result still
equals an uninterrupted run. The output file itself appears atomically, so an interruption never
leaves a half-written dataset.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from anticipation.errors import ConfigError
from anticipation.explore._protocol_base import PioneerFactory, _Protocol, describe
from anticipation.explore.p1_protocol import P1Exploration
from anticipation.explore.p2_protocols import P2TestExploration, P2TrainExploration
from anticipation.explore.rules import (
    SPEED_STEP_MM_S,
    Clearance,
    movement_class,
    p1_velocity_set,
    p2_velocity_set,
    retina_clearance,
    sector_nearest,
)
from anticipation.scales import SCALES

__all__ = [
    "PROTOCOLS",
    "SCALES",
    "SPEED_STEP_MM_S",
    "Clearance",
    "P1Exploration",
    "P2TestExploration",
    "P2TrainExploration",
    "PioneerFactory",
    "collect",
    "describe",
    "make_protocol",
    "movement_class",
    "p1_velocity_set",
    "p2_velocity_set",
    "retina_clearance",
    "sector_nearest",
]


PROTOCOLS: dict[str, type[_Protocol]] = {
    P1Exploration.name: P1Exploration,
    P2TrainExploration.name: P2TrainExploration,
    P2TestExploration.name: P2TestExploration,
}
"""Protocol name -> class (``anticipation collect PROTOCOL``)."""


def make_protocol(protocol_name: str, scale: str = "quick", **overrides: Any) -> _Protocol:
    """The protocol ``protocol_name`` with the amounts of ``scale`` and keyword overrides."""
    if protocol_name not in PROTOCOLS:
        raise ConfigError(f"unknown protocol {protocol_name!r}; allowed: {', '.join(PROTOCOLS)}")
    return PROTOCOLS[protocol_name].for_scale(scale, **overrides)


def collect(
    protocol_name: str,
    scale: str = "quick",
    seed: int | np.random.Generator | None = 0,
    out_path: str | os.PathLike = "dataset.h5",
    progress: bool = True,
    **overrides: Any,
) -> Path:
    """Run protocol ``protocol_name`` at ``scale`` and write its dataset to ``out_path``.

    Args:
        protocol_name: ``"p1"``, ``"p2-train"`` or ``"p2-test"`` (:data:`PROTOCOLS`).
        scale: ``"tiny"``, ``"quick"`` or ``"paper"``.
        seed: the one seed of all randomness.
        out_path: the HDF5 file to write (atomically; an interrupted run resumes from
            ``OUT.partial/``).
        progress: show a progress bar.
        **overrides: protocol parameters to change (e.g. ``keep_rgb=True``).

    Returns:
        ``out_path``.
    """
    return make_protocol(protocol_name, scale, **overrides).collect(
        out_path, seed, progress=progress
    )
