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
from anticipation.errors import ConfigError, NotFittedError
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
    plan = LearnedAvoidancePlan(clf, threshold=0.5, forward_bias=0.1)
    risks = [[0.1, 0.2, 0.3], [0.1, 0.9, 0.3], [0.8, 0.9, 0.7], [0.05, 0.3, 0.4], [0.5, 0.6, 0.5]]
    risks.append([0.45, 0.55, 0.6])  # forward's bias would win, but it is unsafe: the turn
    cmds, status = plan.decide(np.array(risks))
    # forward unless a turn is safer by more than the bias (row 0: 0.2 - 0.1 ties the left
    # turn's 0.1, and a tie goes straight); row 3 turns although forward's 0.3 is below the
    # threshold; a dead end when even the least risky candidate reaches the threshold
    assert cmds[0].tolist() == [60, 60] and cmds[1].tolist() == [20, 50]
    assert cmds[3].tolist() == [20, 50] and cmds[4].tolist() == [0, 0]
    assert cmds[5].tolist() == [20, 50]
    assert status.tolist() == [0, 0, 1, 0, 1, 0] and plan.reader(x[:2]).shape == (2, 3)


def test_recording_examples_label_the_views_before_a_bump():
    from anticipation.act.learned import recording_examples

    images = np.arange(9, dtype=np.float32)[:, None, None] * np.ones((1, 40, 40), np.float32)
    fwd, turn, still = [60.0, 60.0], [20.0, 50.0], [0.0, 0.0]
    commands = np.array([fwd, fwd, fwd, turn, still, fwd, fwd, fwd], np.float32)
    bumped = np.array([0, 0, 1, 1, 0, 0, 0, 0], bool)
    x, c, y = recording_examples(images, commands, bumped, horizon=2)
    # forward held over steps 0-2, bump at 2: view 0 (3 commands before) free, views 1, 2 hit;
    # the turn bumps at once (view 3 hit); the still command is skipped; forward over 5-7
    # without a bump: views 5, 6 free (held 2 more), view 7 dropped (the recording ended)
    assert x[:, 0, 0].tolist() == [0, 1, 2, 3, 5, 6]
    assert y.tolist() == [0, 1, 1, 1, 0, 0] and c[3].tolist() == turn
    with pytest.raises(ConfigError, match=r"expected images \(S \+ 1, 40, 40\)"):
        recording_examples(images[:3], commands, bumped)


def test_load_recording_names_the_file_and_what_it_expects(tmp_path):
    from anticipation.act.learned import load_recording

    bad = tmp_path / "other.npz"
    np.savez(bad, frames=np.zeros(3))
    with pytest.raises(ConfigError, match=r"other\.npz: not a `drive --task explore` recording"):
        load_recording(bad)
    with pytest.raises(ConfigError, match="cannot read it"):
        load_recording(tmp_path / "missing.npz")


def test_drive_learned_policy_learns_from_the_explore_recording(models, tmp_path, capsys):
    ex = tmp_path / "ex"
    wall = next(p for p in shipped_scene_paths("p1-distance") if p.stem == "setup1-20cm")
    args = ["drive", str(wall), "--task", "explore", "--max-steps", "6", "--out", str(ex)]
    assert main([*args, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["collisions"] > 0  # the bumpers fired
    out = tmp_path / "learned"
    args = ["drive", _scene("03-corridor"), "--models", str(models), "--task", "pass"]
    args += ["--max-steps", "2", "--horizon", "3", "--out", str(out), "--policy", "learned"]
    assert main([*args, "--exploration", str(ex / "tactile.npz")]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["policy"] == "learned" and summary["label"] == "passage"
    clf = summary["classifier"]
    assert clf["exploration"].endswith("tactile.npz") and 0 < clf["contacts"] < clf["examples"]
    assert summary["outcome"] in ("stopped", "terminated", "bumped", "max_steps")
    assert 1 <= len(summary["verdicts"]) and len(summary["path"]) == summary["steps"] + 1
    assert (out / "drive.gif").stat().st_size > 0 and (out / "trajectory.png").is_file()
    capsys.readouterr()
    assert main([*args, "--force", "--exploration", str(ex / "summary.json")]) == 2
    err = capsys.readouterr().err
    assert "summary.json" in err and "tactile.npz of `drive --task explore`" in err
    assert main([*args, "--force"]) == 2
    assert "--exploration DATA" in capsys.readouterr().err


def test_drive_learned_policy_reads_labelled_tactile_examples(models, tmp_path, capsys):
    from anticipation.act.tactile import save_examples

    rng = np.random.default_rng(1)
    x = rng.random((40, 40, 40)).astype(np.float32)
    c = CANDIDATES[rng.integers(0, 3, 40)]
    y = (x[:, 25:].mean((1, 2)) > 0.5).astype(np.float32)
    ex = save_examples(tmp_path / "tactile-examples.npz", x, c, y)
    out = tmp_path / "learned"
    args = ["drive", _scene("03-corridor"), "--models", str(models), "--task", "pass"]
    args += ["--max-steps", "2", "--out", str(out), "--policy", "learned"]
    assert main([*args, "--exploration", str(ex)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["classifier"]["examples"] == 40
    assert summary["classifier"]["contacts"] == int(y.sum())
