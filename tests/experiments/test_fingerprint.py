"""The code fingerprint: which source a stored experiment result depends on."""

from __future__ import annotations

import functools
import importlib.util
import sys
from pathlib import Path

import anticipation
from anticipation.experiments.driver import fingerprint as fp
from anticipation.experiments.driver.fingerprint import code_fingerprint
from anticipation.experiments.driver.reproduce import code_fingerprint as reexported


def boom(ctx):
    raise RuntimeError("never run: only its module is fingerprinted")


def test_fingerprint_follows_imports_of_the_package(tmp_path):
    src = tmp_path / "fp_mod.py"
    src.write_text("def run(ctx):\n    from anticipation.experiments import base\n")
    spec = importlib.util.spec_from_file_location("fp_mod", src)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    sys.modules["fp_mod"] = module
    try:
        first = code_fingerprint(module.run)
        imports = fp._imports(src, "fp_mod")
        assert "anticipation.experiments" in imports
        assert "anticipation.experiments.base" in imports
        src.write_text(src.read_text() + "# a comment is a change too\n")
        assert code_fingerprint(module.run) != first
    finally:
        del sys.modules["fp_mod"]
    assert code_fingerprint(functools.partial(boom)) == code_fingerprint(boom)
    assert reexported is code_fingerprint
    package = tmp_path / "pkg"
    package.mkdir()
    (package / "__init__.py").write_text("from .base import Experiment\n")
    (package / "fig.py").write_text("from ..base import Experiment\nfrom . import _pipeline\n")
    relative = fp._imports(package / "__init__.py", "anticipation.experiments")
    assert "anticipation.experiments.base" in relative  # ``from .base import`` style resolved
    nested = fp._imports(package / "fig.py", "anticipation.experiments.p1.fig")
    assert "anticipation.experiments.base" in nested
    assert "anticipation.experiments.p1._pipeline" in nested


def test_an_experiment_importing_base_depends_on_the_context():
    # base re-exports RunContext from context: editing the cache code must rerun experiments
    root = Path(anticipation.__file__).resolve().parent
    base_file = fp._module_file("anticipation.experiments.base", root)
    assert base_file == root / "experiments" / "base.py"
    assert "anticipation.experiments.context" in fp._imports(
        base_file, "anticipation.experiments.base"
    )
    assert fp._module_file("anticipation.experiments", root) == root / "experiments" / "__init__.py"
    assert fp._module_file("anticipation.no_such_module", root) is None
