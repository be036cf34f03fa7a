"""Experiments: the papers' figures and tables, each a registered :class:`Experiment`.

Layout (issue 14):

- ``base.py``, ``sweep.py``: the contract experiment code is written against (experiment,
  target, result and figure records; the run context with its seeds and artifact cache; the
  executors that fan out independent work).
- ``p1/``, ``p2/``, ``p3/``: one package per paper; each public module is one figure or table
  and registers itself on import; private modules (``_pipeline.py``, ...) are that paper's
  shared stages. ``act/`` acts on the papers' judgments in a closed loop (issue 16) and is
  reported in the section of the paper it builds on.
- ``driver/``: what runs the experiments and writes their outputs (``reproduce``, the report,
  the ``results.json`` schema, code fingerprints, the result cache).

:func:`all_experiments` discovers and imports every public module of the paper packages, so
adding an experiment means adding one module, with no central list to edit.
"""

from __future__ import annotations

import importlib
import pkgutil

from anticipation.experiments.base import (
    Experiment,
    ExperimentResult,
    Figure,
    RunContext,
    Target,
    register,
    registered,
)

EXPERIMENT_PACKAGES = ("p1", "p2", "p3", "act")
"""Sub-packages that hold experiment modules: one per paper, and ``act`` for acting on the
papers' judgments in a closed loop (issue 16)."""


def experiment_modules() -> list[str]:
    """Experiment modules relative to this package (``p1.fig7``), sorted by package then name.

    Every public module (no leading underscore) of an experiment package is an experiment
    module; private modules hold shared stages and are imported by the modules that use them.
    """
    out = []
    for package in EXPERIMENT_PACKAGES:
        module = importlib.import_module(f"{__name__}.{package}")
        out += sorted(
            f"{package}.{m.name}"
            for m in pkgutil.iter_modules(module.__path__)
            if not m.name.startswith("_")
        )
    return out


def all_experiments() -> dict[str, Experiment]:
    """Import every experiment module and return the registry, id -> experiment."""
    for name in experiment_modules():
        importlib.import_module(f"{__name__}.{name}")
    return registered()


__all__ = [
    "EXPERIMENT_PACKAGES",
    "Experiment",
    "ExperimentResult",
    "Figure",
    "RunContext",
    "Target",
    "all_experiments",
    "experiment_modules",
    "register",
]
