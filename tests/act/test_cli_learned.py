"""``anticipation drive`` end to end on tiny models, and the learned contact policy."""

from __future__ import annotations

import json

import numpy as np
import pytest

from anticipation.act.learned import (
    CANDIDATES,
    ContactClassifier,
    LearnedAvoidancePlan,
    tactile_examples,
)
from anticipation.cli import main
from anticipation.errors import NotFittedError
from anticipation.world.scene import shipped_scene_paths


def _scene(name: str) -> str:
    return str(next(p for p in shipped_scene_paths("p1-deadend") if p.stem == name))


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from _p1_synthetic import make_dataset
    from anticipation.models.pixel_mlp import PixelForwardModel

    root = tmp_path_factory.mktemp("models")
    data = make_dataset(np.random.default_rng(0), n_sequences=6, steps=2)
    PixelForwardModel(epochs=1, radius=2, n_hidden=3, progress=False).fit(data).save(
        root / "forward"
    )
    return root


def test_drive_pass_writes_gif_png_and_summary(models, tmp_path, capsys):
    out = tmp_path / "run"
    args = ["drive", _scene("03-corridor"), "--models", str(models), "--task", "pass"]
    args += ["--max-steps", "2", "--horizon", "3", "--out", str(out), "--json"]
    assert main(args) == 0
    brief = json.loads(capsys.readouterr().out)
    assert brief["task"] == "pass" and brief["steps"] <= 2
    summary = json.loads((out / "summary.json").read_text())
    assert summary["replan_every"] == 3 and len(summary["path"]) == summary["steps"] + 1
    assert (out / "drive.gif").stat().st_size > 0 and (out / "trajectory.png").is_file()
    assert main(args) == 2  # --out exists: refused without --force
    assert "exists" in capsys.readouterr().err
    assert main([*args, "--force", "--replan-every", "inf"]) == 0


def test_drive_explore_and_bad_options(tmp_path, capsys):
    out = tmp_path / "ex"
    args = ["drive", _scene("01-u"), "--task", "explore", "--max-steps", "3", "--out", str(out)]
    assert main(args) == 0
    data = np.load(out / "tactile.npz")
    assert data["images"].shape == (4, 40, 40) and data["bumped"].shape == (3,)
    assert main(["drive", _scene("01-u"), "--task", "pass", "--out", str(tmp_path / "x")]) == 2
    assert "--models" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main([*args, "--replan-every", "0"])


class _Data:
    """Two sequences of one command: one ends at a contact in interval 3, one runs out."""

    frames = np.zeros((7, 40, 40), np.float32)
    src = np.array([0, 0, 1, 3, 3, 4, 5])
    dst = np.array([0, 1, 2, 3, 4, 5, 6])
    step = np.array([0, 2, 3, 0, 2, 3, 4])
    sequence = np.array([0, 0, 0, 1, 1, 1, 1])
    commands = np.array([[0, 0], [60, 60], [60, 60], [0, 0]] + [[-40, -40]] * 3, np.float32)
    metadata = {"contacts": [{"sequence": 0, "step": 4, "command": [60, 60]}]}


def test_tactile_examples_label_the_images_before_a_contact():
    x, c, y = tactile_examples(_Data(), horizon=2)
    # sequence 0: images 1..3, contact in interval 4 -> img1 (3 before) free, img2, img3 hit;
    # sequence 1: images 1..4 without contact -> img1, img2 free, img3, img4 dropped
    assert y.tolist() == [0.0, 1.0, 1.0, 0.0, 0.0]
    assert c[0].tolist() == [60.0, 60.0] and x.shape == (5, 40, 40)


def test_learned_plan_turns_away_from_risk_and_stops_when_nothing_is_safe():
    rng = np.random.default_rng(0)
    x = rng.random((200, 40, 40)).astype(np.float32)
    c = CANDIDATES[rng.integers(0, 3, 200)]
    y = (x[:, :20].mean((1, 2)) > 0.5).astype(np.float32)
    with pytest.raises(NotFittedError):
        ContactClassifier().predict_proba(x[:1], c[:1])
    clf = ContactClassifier(epochs=5).fit(x, c, y)
    assert clf.predict_proba(x[:4], c[:4]).shape == (4,)
    plan = LearnedAvoidancePlan(clf, threshold=0.5)
    cmds, status = plan.decide(np.array([[0.1, 0.2, 0.3], [0.1, 0.9, 0.3], [0.8, 0.9, 0.7]]))
    assert cmds[0].tolist() == [60, 60] and cmds[1].tolist() == [20, 50]
    assert status.tolist() == [0, 0, 1] and plan.reader(x[:2]).shape == (2, 3)
