"""``anticipation drive --task goal`` end to end on a tiny sector model (P2 §3.2, issue 16)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from anticipation.cli import main
from anticipation.world.scene import shipped_scene_paths


@pytest.fixture(scope="module")
def sector_models(tmp_path_factory):
    from anticipation.models.sector_mlp import SectorForwardModel

    rng = np.random.default_rng(0)
    s = rng.uniform(40, 80, (200, 10))
    c = rng.choice([-40.0, 0.0, 40.0], (200, 2))
    root = tmp_path_factory.mktemp("goal-models")
    SectorForwardModel(epochs=20).fit((s, c, s + c[:, :1] / 40)).save(root / "sector")
    return root  # --models DIR holding sector/


def test_drive_goal_writes_gif_png_and_summary(sector_models, tmp_path, capsys):
    circle = str(next(iter(shipped_scene_paths("p2-circle"))))
    out = tmp_path / "goal"
    args = ["drive", circle, "--models", str(sector_models), "--task", "goal", "--sector", "3"]
    args += ["--target", "55", "--replan-every", "1", "--max-steps", "2", "--max-links", "2"]
    assert main([*args, "--out", str(out), "--json"]) == 0
    brief = json.loads(capsys.readouterr().out)
    assert brief["task"] == "goal" and brief["steps"] <= 2
    summary = json.loads((out / "summary.json").read_text())
    assert summary["sector"] == 3 and summary["target"] == 55.0 and summary["replan_every"] == 1
    assert summary["policy"] is None and summary["outcome"] in ("reached", "max_steps")
    assert summary["error_px"] == pytest.approx(abs(summary["final"] - 55.0))
    assert summary["error_px"] == pytest.approx(brief["error_px"])
    # K = 1: one command per cycle; a last cycle that sees the goal reached executes nothing
    reached = summary["outcome"] == "reached"
    assert summary["cycles"] == summary["steps"] + reached == len(summary["verdicts"])
    assert len(summary["commands"]) == summary["steps"] and summary["collisions"] == 0
    assert len(summary["path"]) == summary["steps"] + 1
    assert (out / "drive.gif").stat().st_size > 0 and (out / "trajectory.png").is_file()
    no_target = args[: args.index("--target")] + args[args.index("--target") + 2 :]
    assert main([*no_target, "--out", str(tmp_path / "x")]) == 2
    assert "--task goal needs --sector K and --target PX" in capsys.readouterr().err
