"""The command line's messages: one place for errors, outputs checked first, bounded options,
clear verdicts and interrupts (issues 19 and 20)."""

from __future__ import annotations

import errno
import json
from pathlib import Path

import numpy as np
import pytest

from anticipation.cli import _checks, main, p1_judge
from anticipation.world.scene import shipped_scene_paths


def _failing(exc: BaseException):
    def handler(args):
        raise exc

    return handler


def _oserror(cls, code, text, name):
    return cls(code, text, name)


def _run_failing(monkeypatch, exc: BaseException) -> int:
    """``main`` with a command whose handler raises ``exc``."""
    from anticipation import cli

    parser = cli.build_parser()
    args = parser.parse_args(["show", "s.yaml"])
    args.handler = _failing(exc)
    monkeypatch.setattr(parser, "parse_args", lambda argv=None: args)
    monkeypatch.setattr(cli, "build_parser", lambda: parser)
    return main([])


@pytest.mark.parametrize(
    ("exc", "expected"),
    [
        (_oserror(PermissionError, errno.EACCES, "Permission denied", "/d/x.h5"), "/d/x.h5"),
        (_oserror(OSError, errno.ENOSPC, "No space left", "/d/x.h5"), "no space left"),
        (_oserror(IsADirectoryError, errno.EISDIR, "Is a directory", "/d"), "a file was expected"),
        (OSError("Can't read data (filter returned failure)"), "filter returned failure"),
        (MemoryError(), "out of memory"),
        (RecursionError("maximum recursion depth exceeded"), "nested too deeply"),
    ],
)
def test_errors_become_one_line_and_status_2(monkeypatch, capsys, exc, expected):
    rc = _run_failing(monkeypatch, exc)
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("anticipation: error: ") and err.count("\n") == 1
    assert expected in err and "Traceback" not in err


def test_library_errors_are_covered(monkeypatch, capsys):
    from rosbags.highlevel import AnyReaderError
    from safetensors import SafetensorError

    for exc in (SafetensorError("header too large"), AnyReaderError("bad message bytes")):
        assert _run_failing(monkeypatch, exc) == 2
        assert str(exc) in capsys.readouterr().err


def test_a_bug_still_shows_its_traceback(monkeypatch):
    with pytest.raises(ZeroDivisionError):
        _run_failing(monkeypatch, ZeroDivisionError("bug"))


def test_collect_interrupt_says_it_resumes(tmp_path, monkeypatch, capsys):
    from anticipation.explore import protocols

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(protocols, "make_protocol", interrupted)
    out = tmp_path / "p1.h5"
    assert main(["collect", "p1", "--out", str(out), "--scale", "tiny"]) == 130
    err = capsys.readouterr().err
    assert f"{out}.partial/" in err and "resumes" in err and "no partial files" not in err
    assert main(["collect", "p1", "--out", str(out), "--no-resume"]) == 130
    assert "no partial files were left" in capsys.readouterr().err


def test_outputs_are_checked_before_the_work(tmp_path, capsys):
    (tmp_path / "adir").mkdir()
    (tmp_path / "afile").write_text("x")
    (tmp_path / "model").mkdir()
    cases = [
        (["collect", "p1", "--out", str(tmp_path / "adir")], "is a directory"),
        (["collect", "p1", "--out", str(tmp_path / "afile" / "x.h5")], "is not a directory"),
        (["collect", "p1", "--out", str(tmp_path / "afile")], "pass --force"),
        (["p3", "record", "object", "--out", str(tmp_path / "afile")], "pass --force"),
        (["train", "forward", "--data", "none.h5", "--out", str(tmp_path / "afile")], "is a file"),
        (
            ["train", "denoiser", "--data", "none.h5", "--out", str(tmp_path / "model")]
            + ["--noise-from", str(tmp_path / "model")],
            "exists; pass --force",
        ),
        (["train", "sector", "--data", "none.h5", "--out", str(tmp_path / "model")], "--force"),
        (["train", "ctrnn", "--recording", "object", "--out", str(tmp_path / "model")], "--force"),
        (["p3", "track", "--models", "m", "--out", str(tmp_path / "model")], "--force"),
        (["collect", "p1", "--out", "/proc/anticipation-test/x.h5"], "cannot write in /proc"),
    ]
    for argv, expected in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert expected in err and "--out" in err, (argv, err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["adir", "afile", "model"]


def test_check_out_accepts_a_new_path_and_a_forced_one(tmp_path):
    assert _checks.check_out(tmp_path / "new" / "deeper" / "m", "dir") == tmp_path / "new/deeper/m"
    assert not (tmp_path / "new").exists()
    (tmp_path / "m").mkdir()
    assert _checks.check_out(tmp_path / "m", "dir", force=True) == tmp_path / "m"


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["judge", "distance", "s.yaml", "--models", "m", "--max-steps", "1000000000"], "<= 10000"),
        (["judge", "distance", "s.yaml", "--models", "m", "--seed", "-1"], "an integer >= 0"),
        (["show", "s.yaml", "--seed", str(2**32)], "<= 4294967295"),
        (["collect", "p1", "--out", "x.h5", "--workers", "0"], "an integer >= 1"),
        (["plan", "goal", "s.yaml", "--sector", "3", "--target", "nan", "--models", "m"], "finite"),
        (["train", "forward", "--data", "d", "--out", "o", "--held-out", "1"], "< 1"),
        (["reproduce", "--seed", "-3"], "--seed: must be an integer >= 0"),
    ],
)
def test_unbounded_and_negative_options_are_refused(capsys, argv, expected):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert expected in capsys.readouterr().err


def test_too_many_epochs_are_refused(capsys):
    assert main(["train", "forward", "--data", "d", "--out", "o", "--epochs", "10000000"]) == 2
    assert "--epochs must be an integer in [1, 100000]" in capsys.readouterr().err


class _StandStill:
    """An anticipator whose images never change: no stop condition is ever met."""

    forward = None

    def step(self, images, commands):
        return images.clone()


@pytest.fixture
def standing_world(monkeypatch):
    class FakeScene:
        label, distance_m = None, None

    class FakeRetina:
        robot_center = (19.5, 19.5)

    image = np.zeros((40, 40), np.float32)
    monkeypatch.setattr(
        p1_judge, "observe_retina", lambda path, seed: (FakeScene(), FakeRetina(), image)
    )
    monkeypatch.setattr(p1_judge, "load_anticipator", lambda models: _StandStill())


def test_an_undecided_judgment_says_so(standing_world, capsys):
    task = "distance"  # an empty image never comes within the stop distance
    args = ["judge", task, "s.yaml", "--models", "m", "--max-steps", "7"]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "undecided: no stop condition within 7 steps" in text and "None" not in text
    assert main([*args, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["verdict"] is None and out["decided"] is False
    assert out["reason"] == "undecided: no stop condition within 7 steps"
    if task == "distance":
        assert out["travel_m"] is None and out["time_to_contact_s"] is None


def test_verdict_texts():
    reason = "undecided: no stop condition within 200 steps"
    undecided = {"task": "dead-end", "decided": False, "reason": reason, "verdict": None}
    assert p1_judge._verdict_text(undecided) == reason
    decided = {"task": "dead-end", "decided": True, "verdict": "dead_end"}
    assert p1_judge._verdict_text(decided) == "dead end"
    reached = {"task": "distance", "decided": True, "steps": 6, "travel_m": 0.6}
    assert (
        p1_judge._verdict_text(reached) == "obstacle reached after 6 steps of 10 cm (about 0.6 m)"
    )


class _Inverting:
    """A forward model as bad as can be: it predicts the negative image."""

    def predict(self, images, commands):
        return 1.0 - np.asarray(images)


def test_an_under_trained_model_gives_a_warning():
    from anticipation.cli._model_check import under_training_warning
    from anticipation.sensing.retina import Retina
    from anticipation.world.scene import load_scene

    scene = load_scene(sorted(shipped_scene_paths("p1-deadend"))[0])
    warning = under_training_warning(scene, Retina(), _Inverting(), 0, "models/forward")
    assert (
        warning.startswith("models/forward: the forward model predicts")
        and "under-trained" in warning
    )
    assert under_training_warning(object(), Retina(), _Inverting(), 0, "m") == ""
    assert under_training_warning(scene, Retina(), None, 0, "m") == ""


@pytest.fixture(scope="module")
def untrained_sector_model(tmp_path_factory):
    """A sector model after one RPROP epoch (``--models DIR`` holding ``sector/``)."""
    from anticipation.models.sector_mlp import SectorForwardModel

    rng = np.random.default_rng(0)
    s = rng.uniform(40, 80, (150, 10))
    c = rng.choice([-40.0, 0.0, 40.0], (150, 2))
    root = tmp_path_factory.mktemp("untrained")
    SectorForwardModel(epochs=1, seed=0).fit((s, c, rng.uniform(40, 80, (150, 10)))).save(
        root / "sector"
    )
    return root


def test_sector_commands_warn_of_an_under_trained_model(untrained_sector_model, tmp_path, capsys):
    circle = str(next(iter(shipped_scene_paths("p2-circle"))))
    models = str(untrained_sector_model)
    goal = ["--sector", "0", "--target", "55", "--max-links", "2"]
    runs = {
        "judge center": ["judge", "center", circle, "--models", models, "--json"],
        "plan goal": ["plan", "goal", circle, "--models", models, *goal, "--json"],
        "drive": ["drive", circle, "--models", models, "--task", "goal", *goal]
        + ["--max-steps", "1", "--out", str(tmp_path / "drive"), "--json"],
    }
    used = {"judge center": "verdict", "plan goal": "plan", "drive": "drive"}
    for name, argv in runs.items():
        assert main(argv) == 0, name
        captured = capsys.readouterr()
        err = [line for line in captured.err.splitlines() if "warning" in line]
        assert len(err) == 1, (name, captured.err)
        assert err[0].startswith(f"anticipation: warning: {models}/sector: the sector model")
        assert "no better than 'sectors unchanged'" in err[0]
        assert f"the {used[name]} may mean nothing" in err[0]
        assert "anticipation train sector --scale quick" in err[0]
        out = json.loads(captured.out.strip().splitlines()[-1])
        assert out["warnings"] == [err[0].removeprefix("anticipation: warning: ")], name
    summary = json.loads((tmp_path / "drive" / "summary.json").read_text())
    assert len(summary["warnings"]) == 1


def test_a_sector_model_is_rated_against_sectors_unchanged():
    from anticipation.cli._model_check import SECTOR_COMMANDS, sector_errors, sector_warning
    from anticipation.sensing.sectors import SectorSensor
    from anticipation.world.omnicam import p2_camera
    from anticipation.world.pioneer import PioneerWorld
    from anticipation.world.scene import load_scene

    scene = load_scene(next(iter(shipped_scene_paths("p2-circle"))))
    world = PioneerWorld(scene, camera=p2_camera(), seed=5, speed_noise_mm_s=0.0)
    truth = []
    for vl, vr in SECTOR_COMMANDS:  # the world's next sectors, under other camera noise
        world.reset()
        world.step(vl, vr)
        truth.append(SectorSensor(world.camera).process(world.observe()))

    class Oracle:
        def predict(self, sensors, commands):
            return np.asarray(truth, dtype=np.float64)

    class Unchanged:
        def predict(self, sensors, commands):
            return np.asarray(sensors)

    class Shifted:
        def predict(self, sensors, commands):
            return np.asarray(sensors) + 5.0

    err = sector_errors(scene, Unchanged(), 0)
    assert err is not None and err["model"] == pytest.approx(err["unchanged"]) and err["model"] > 0
    assert sector_warning(scene, Unchanged(), 0, "m", "verdict").startswith("m: the sector model")
    assert sector_warning(scene, Shifted(), 0, "m", "plan") != ""
    assert sector_errors(object(), Unchanged(), 0) is None
    good = sector_errors(scene, Oracle(), 0)
    assert good["model"] < 0.2 * good["unchanged"]
    assert sector_warning(scene, Oracle(), 0, "m", "verdict") == ""


def test_p3_predictors_are_rated_against_unchanged():
    from anticipation.cli._model_check import ctrnn_errors, p3_warnings
    from anticipation.models.ctrnn import CTRNN
    from anticipation.simulate.tracking import P3Models

    rng = np.random.default_rng(0)
    untrained = P3Models(
        CTRNN(n_epochs=1, seed=0, progress=False).fit(list(rng.uniform(0, 1, (5, 8, 4)))),
        CTRNN(n_epochs=1, seed=0, progress=False).fit(list(rng.uniform(0, 1, (3, 10, 2)))),
        Path("p3-models"),
    )
    err = ctrnn_errors(untrained, 0)
    assert sorted(err) == ["feature", "self_motion"]
    assert all(e["model"] >= e["unchanged"] > 0 for e in err.values())
    warnings = p3_warnings(untrained, 0, "p3-models")
    assert [w.split(":")[0] for w in warnings] == ["p3-models/self_motion", "p3-models/feature"]
    assert "no better than 'cup where last seen'" in warnings[1]
    assert "train ctrnn --recording object" in warnings[1]
    assert p3_warnings(P3Models(None, None, Path("x")), 0, "x") == []


def test_the_estimate_is_labelled(capsys):
    from anticipation.cli import _recipes

    _recipes.say_estimate("train x", 150.0, "a reference")
    err = capsys.readouterr().err
    assert "expected about 2 min (an estimate from a reference" in err


def test_readme_names_the_trust_model_of_the_scheduler():
    text = (Path(__file__).resolve().parents[2] / "README.md").read_text("utf-8")
    section = text[text.index("## The other commands") :]
    assert "pickle" in section.split("\n## ")[0] and "trust" in section.split("\n## ")[0]
