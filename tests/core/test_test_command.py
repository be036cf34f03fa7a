"""The README's test command: what CI runs, and honest about chromium (issue 19)."""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM_PART = "(command -v chromium"
SKIP_NOTE = "chromium could not be installed: the browser test will be skipped"


def readme_test_command() -> str:
    """The one-line command of the README block that follows "run the whole test suite"."""
    text = (ROOT / "README.md").read_text("utf-8")
    after = text[text.index("Install and run the whole test suite:") :]
    block = re.search(r"```bash\n(.*?)\n```", after, re.S)
    assert block is not None
    lines = block.group(1).splitlines()
    assert len(lines) == 1
    return lines[0]


def ci_command() -> str:
    """The command ``.ci/run`` runs: its last line, after ``set`` and ``cd``."""
    lines = (ROOT / ".ci" / "run").read_text("utf-8").rstrip("\n").splitlines()
    assert lines[0] == "#!/usr/bin/env bash"
    assert lines[-3:-1] == ["set -euo pipefail", 'cd "$(dirname "$0")/.."']
    return lines[-1]


def chromium_step(command: str) -> str:
    """The parenthesised chromium step of ``command`` (parentheses matched outside quotes)."""
    start = command.index(CHROMIUM_PART)
    depth, quote = 0, None
    for i, ch in enumerate(command[start:], start):
        if quote:
            quote = None if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch == "(":
            depth += 1
        elif ch == ")":
            depth -= 1
            if depth == 0:
                return command[start : i + 1]
    raise AssertionError(f"unbalanced parentheses in {command!r}")


def test_ci_runs_exactly_the_readme_test_command():
    assert ci_command() == readme_test_command()
    assert readme_test_command().endswith(" && .venv/bin/python -m pytest")


def test_chromium_is_installed_without_recommends_and_nothing_is_upgraded():
    command = readme_test_command()
    step = chromium_step(command)
    assert "apt-get install -y -qq --no-install-recommends chromium" in step
    assert re.search(r"\bupgrade\b|dist-upgrade|full-upgrade", command) is None
    assert command.count("apt-get install") == 1


def _fake_bin(tmp_path: Path, apt_status: int | None) -> dict[str, str]:
    """A PATH without chromium; ``apt-get`` exits ``apt_status`` (``None``: no apt-get)."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    if apt_status is not None:
        stub = bin_dir / "apt-get"
        stub.write_text(
            f'#!/bin/sh\necho "apt-get $*" >> {tmp_path / "calls"}\nexit {apt_status}\n'
        )
        stub.chmod(0o755)
    return {**os.environ, "PATH": str(bin_dir)}


@pytest.mark.parametrize("apt_status", [None, 100], ids=["no apt-get", "apt-get fails"])
def test_a_failed_chromium_install_says_so_and_the_tests_still_run(tmp_path, apt_status):
    step = chromium_step(readme_test_command())
    # the step, then what follows it in the command: pytest stands in as "echo ran"
    out = subprocess.run(
        ["/bin/bash", "-c", f"{step} && echo ran-the-tests"],
        env=_fake_bin(tmp_path, apt_status),
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines()[-2:] == [SKIP_NOTE, "ran-the-tests"]
    if apt_status is not None:
        assert (tmp_path / "calls").read_text().splitlines() == ["apt-get update -qq"]


def test_a_successful_install_is_quiet_and_runs_the_tests(tmp_path):
    step = chromium_step(readme_test_command())
    out = subprocess.run(
        ["/bin/bash", "-c", f"{step} && echo ran-the-tests"],
        env=_fake_bin(tmp_path, 0),
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0 and out.stdout.splitlines() == ["ran-the-tests"]
    assert (tmp_path / "calls").read_text().splitlines() == [
        "apt-get update -qq",
        "apt-get install -y -qq --no-install-recommends chromium",
    ]
