"""Experiments: one module per paper figure or table, and the reproduce machinery.

Experiment modules are named ``p1_*.py``, ``p2_*.py``, ``p3_*.py``; each registers its
experiments with :func:`anticipation.experiments.base.register` on import.
:func:`all_experiments` discovers and imports them all, so adding an experiment means adding
one module, with no central list to edit.
"""

from __future__ import annotations

import importlib
import pkgutil

from anticipation.experiments.base import Experiment, registered

PAPER_PREFIXES = ("p1_", "p2_", "p3_", "act_")
"""Module prefixes of experiment modules: one per paper, and ``act_`` for acting on the
papers' judgments in a closed loop (issue 16; reported in the section of the paper it builds on)."""


def experiment_modules() -> list[str]:
    """Names of the experiment modules of this package, sorted (report order within a paper)."""
    return sorted(
        m.name for m in pkgutil.iter_modules(__path__) if m.name.startswith(PAPER_PREFIXES)
    )


def all_experiments() -> dict[str, Experiment]:
    """Import every experiment module and return the registry, id -> experiment."""
    for name in experiment_modules():
        importlib.import_module(f"anticipation.experiments.{name}")
    return registered()
