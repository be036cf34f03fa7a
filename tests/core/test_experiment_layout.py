"""The experiments layer's layout (issue 14): small modules, figures apart, a CLI on public names.

- no module of ``experiments/`` is over about 250 lines (checked as at most 250);
- a figure module (a public module of ``experiments/p1``, ``p2``, ``p3``, ``act``) never
  imports another figure module: what two figures share lives in the paper's private modules
  or in the library;
- the CLI imports only public names of the library: no private module (``_pipeline``) and no
  private name (``_helper``) from outside ``anticipation.cli``. The package's own
  infrastructure (:data:`INTERNALS`: atomic files, seeding) serves every layer and is exempt.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "src" / "anticipation"
EXPERIMENTS = SRC / "experiments"
MAX_LINES = 250
FIGURE_PACKAGES = ("p1", "p2", "p3", "act")
WRAPPERS = {"anticipation.experiments.p1.variants", "anticipation.experiments.act.variants"}
"""Modules that register twins of other figure modules (``p1.fig13.transport``,
``act.pass.transport``): they import the modules they wrap, so that a change to one reruns its
twin too (the code fingerprint follows imports). They draw no figure of their own."""
INTERNALS = {"anticipation._atomic", "anticipation._seeding"}
"""Package-wide infrastructure, private to the package but not to any layer."""


def _imported(path: Path) -> set[tuple[str, str]]:
    """``(module, name)`` pairs of every absolute ``anticipation`` import in ``path``."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text("utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.update((node.module, alias.name) for alias in node.names)
        elif isinstance(node, ast.Import):
            out.update((alias.name, "") for alias in node.names)
    return {(m, n) for m, n in out if m == "anticipation" or m.startswith("anticipation.")}


def _figure_modules() -> dict[str, Path]:
    return {
        f"anticipation.experiments.{pkg}.{path.stem}": path
        for pkg in FIGURE_PACKAGES
        for path in sorted((EXPERIMENTS / pkg).glob("*.py"))
        if not path.name.startswith("_")
    }


@pytest.mark.parametrize(
    "path", sorted(EXPERIMENTS.rglob("*.py")), ids=lambda p: str(p.relative_to(EXPERIMENTS))
)
def test_no_experiments_module_is_over_250_lines(path):
    n = len(path.read_text("utf-8").splitlines())
    assert n <= MAX_LINES, f"{path.relative_to(SRC)} has {n} lines (at most {MAX_LINES})"


def test_figure_modules_never_import_each_other():
    figures = _figure_modules()
    bad = []
    for name, path in figures.items():
        if name in WRAPPERS:
            continue
        for module, imported in _imported(path):
            target = f"{module}.{imported}" if f"{module}.{imported}" in figures else module
            if target in figures and target != name:
                bad.append(f"{name} imports {target}")
    assert bad == []


def test_the_cli_imports_only_public_library_names():
    bad = []
    for path in sorted((SRC / "cli").glob("*.py")):
        for module, name in _imported(path):
            if module.startswith("anticipation.cli") or module in INTERNALS:
                continue
            parts = module.split(".")
            private_name = name.startswith("_") and not name.startswith("__")
            if any(p.startswith("_") for p in parts) or private_name:
                bad.append(f"{path.name}: from {module} import {name}")
    assert bad == []
