"""The command line's help: fast (no torch), and every option documented (issue 19)."""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from anticipation.cli import build_parser


def _parsers(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()):
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _parsers(sub, (*path, name))


def test_every_option_and_argument_has_help():
    missing = [
        f"{' '.join(path)} {action.dest}"
        for path, parser in _parsers(build_parser())
        for action in parser._actions
        if not isinstance(action, argparse._SubParsersAction) and not action.help
    ]
    assert missing == []


def test_building_the_parser_and_every_help_imports_nothing_heavy():
    paths = [list(p) for p, _ in _parsers(build_parser())]
    code = f"""
import json, sys
from anticipation.cli import main
for path in {json.dumps(paths)}:
    try:
        main(path + ["--help"])
    except SystemExit:
        pass
heavy = ("torch", "h5py", "scipy", "matplotlib", "safetensors", "rosbags")
print(json.dumps(sorted(m for m in sys.modules if m.split(".")[0] in heavy
      or m.startswith(("anticipation.models", "anticipation.experiments")))))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []


def test_the_parser_constants_equal_the_library_ones():
    from anticipation import scales
    from anticipation.cli import explore, reproduce
    from anticipation.explore import protocols
    from anticipation.explore.protocols import PROTOCOLS

    assert sorted(explore.PROTOCOL_NAMES) == sorted(PROTOCOLS)
    # one list of scales: every module uses the same object
    for module in (explore, reproduce, protocols):
        assert module.SCALES is scales.SCALES


def test_every_train_command_has_a_scale_defaulting_to_quick():
    parser = build_parser()
    for kind in ("forward", "denoiser", "sector", "ctrnn"):
        args = ["--data", "d", "--out", "o"] if kind != "ctrnn" else ["--out", "o"]
        assert parser.parse_args(["train", kind, *args]).scale == "quick"


def test_recipes_come_from_the_pipelines():
    from anticipation.cli import _recipes as R

    assert R.forward_recipe("p1", "paper")["epochs"] == 2000
    assert R.forward_recipe("p1", "quick")["epochs"] == 200
    assert R.sector_epochs("paper") == 3000
    assert R.ctrnn_recipe("object", "quick") == {"epochs": 800, "n": 46}
    assert R.denoiser_recipe("quick")["max_images"] == 1500
    seconds, reference = R.epoch_estimate("p1", 2000, 8498)
    assert 5000 < seconds < 6500 and "8 498 patterns" in reference


def test_python_dash_m_runs_the_command():
    out = subprocess.run(
        [sys.executable, "-m", "anticipation.cli", "--version"], capture_output=True, text=True
    )
    assert out.returncode == 0 and out.stdout.startswith("anticipation ")


ROOT = Path(__file__).resolve().parents[2]
OUTSIDE = ("../shared", "DESIGN.md", "papers/README.md")
"""Paths a clone does not contain: the project's working notes outside the repository."""


def test_no_help_text_or_document_points_outside_the_repository():
    texts = {
        " ".join(("anticipation", *path)): p.format_help() for path, p in _parsers(build_parser())
    }
    texts["README.md"] = (ROOT / "README.md").read_text("utf-8")
    for doc in sorted((ROOT / "docs").glob("*.md")):
        texts[f"docs/{doc.name}"] = doc.read_text("utf-8")
    assert len(texts) > 25
    found = sorted(
        f"{where}: {bad}" for where, text in texts.items() for bad in OUTSIDE if bad in text
    )
    assert found == []


def test_no_source_docstring_cites_a_file_outside_the_repository():
    files = [*sorted((ROOT / "src" / "anticipation").rglob("*.py")), ROOT / "pyproject.toml"]
    found = [
        f"{f.relative_to(ROOT)}: {bad}"
        for f in files
        for bad in OUTSIDE
        if bad in f.read_text("utf-8")
    ]
    assert found == []


def test_the_p1_estimate_agrees_with_its_reference_points():
    """The formula gives what its reference text says was measured (issue 19: tiny was off)."""
    from anticipation.cli import _recipes as R

    seconds, reference = R.epoch_estimate("p1", 1, 8498)
    assert "2.9 s per RPROP epoch on 8 498 patterns" in reference
    assert seconds == pytest.approx(2.9, rel=0.05)
    low, high = (float(x) for x in re.search(r"([\d.]+)-([\d.]+) s on 240", reference).groups())
    assert low <= R.epoch_estimate("p1", 1, 240)[0] <= high
