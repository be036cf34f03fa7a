"""docs/scenes.md: its examples and its error message are what the code does."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from anticipation.errors import SceneError
from anticipation.world.scene import LABELS, load_scene

DOC = Path(__file__).resolve().parents[2] / "docs" / "scenes.md"


def _blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", DOC.read_text("utf-8"), flags=re.S)


def test_the_documented_yaml_example_loads(tmp_path):
    (example,) = _blocks("yaml")
    path = tmp_path / "example.yaml"
    path.write_text(example)
    scene = load_scene(path)
    assert scene.label == "dead_end" and len(scene.bricks) == 1 and scene.border is not None


def test_the_documented_python_example_writes_a_valid_scene(tmp_path, monkeypatch):
    (code,) = _blocks("python")
    monkeypatch.chdir(tmp_path)
    exec(compile(code, str(DOC), "exec"), {})  # noqa: S102  (our own documentation)
    assert len(load_scene(tmp_path / "wall-ahead.yaml").bricks) == 3


def test_the_documented_labels_are_the_allowed_ones():
    (example,) = _blocks("yaml")
    documented = re.search(r"ground truth: ([a-z_ |]+)\n", example).group(1)
    assert tuple(documented.replace(" ", "").split("|")) == LABELS


def test_the_documented_error_message_is_the_real_one(tmp_path):
    (example,) = _blocks("yaml")
    path = tmp_path / "a.yaml"
    path.write_text(example.replace("size: [0.24, 0.071, 0.115]", "size: [-0.2, 0.071, 0.115]"))
    with pytest.raises(SceneError) as err:
        load_scene(path)
    message = str(err.value).replace(str(tmp_path) + os.sep, "")
    documented = re.search(r"e\.g\. `(a\.yaml: [^`]+)`", " ".join(DOC.read_text().split()))
    assert documented.group(1) == message
