"""The layer contracts of pyproject.toml's [tool.importlinter], checked with import-linter.

Perception and planning (``sensing``, ``models``, ``denoise``, ``simulate``) must not import the
world (ground truth) or the experiments and CLI above them, and no lower layer imports a higher
one. The second test shows that the check fails on a broken contract, so a pass means something.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
LINT_IMPORTS = Path(sys.executable).parent / "lint-imports"


def _lint(*args: str) -> subprocess.CompletedProcess:
    assert LINT_IMPORTS.is_file(), (
        f"{LINT_IMPORTS} is missing; install the test extra: pip install -e '.[test]'"
    )
    return subprocess.run(
        [str(LINT_IMPORTS), "--no-cache", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_the_layer_contracts_hold():
    res = _lint()
    assert res.returncode == 0, res.stdout + res.stderr
    assert "0 broken" in res.stdout
    for name in (
        "sensing, models, denoise and simulate never import world, experiments or cli KEPT",
        "lower layers never import higher ones KEPT",
    ):
        assert name in res.stdout


def test_a_broken_contract_fails(tmp_path):
    # experiments import the world (to score judgments against ground truth), so forbidding it
    # must break
    config = tmp_path / "contracts.toml"
    config.write_text(
        '[tool.importlinter]\nroot_package = "anticipation"\n\n'
        "[[tool.importlinter.contracts]]\n"
        'name = "experiments without world"\ntype = "forbidden"\n'
        'source_modules = ["anticipation.experiments"]\n'
        'forbidden_modules = ["anticipation.world"]\n',
        "utf-8",
    )
    res = _lint("--config", str(config))
    assert res.returncode != 0
    assert "BROKEN" in res.stdout
