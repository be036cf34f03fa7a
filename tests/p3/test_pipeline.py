import json

import numpy as np
import pytest

from anticipation.cli import main
from anticipation.experiments.base import RunContext, registered
from anticipation.experiments.p3 import _pipeline as P
from anticipation.explore.head_recording import (
    load_recording,
    record_object_motion,
    record_self_motion,
    save_recording,
)


def test_recordings_round_trip_and_are_deterministic(tmp_path):
    a = record_self_motion(n_samples=5, seed=2)
    b = record_self_motion(n_samples=5, seed=2)
    assert a.names == ["idle", "left", "right", "down", "up"]
    for x, y in zip(a.sequences, b.sequences, strict=True):
        np.testing.assert_array_equal(x, y)
    # left: the cup drifts right in the image and the yaw reading rises
    assert a.sequences[1][-1, 0] > 0.55 and a.sequences[1][-1, 2] > a.sequences[1][0, 2]
    save_recording(a, tmp_path / "sm.h5")
    back = load_recording(tmp_path / "sm.h5", "self-motion")
    np.testing.assert_array_equal(back.sequences[3], a.sequences[3])
    obj = record_object_motion(n_sequences=3, length_range=(30, 31), seed=0)
    assert all(s.shape[1] == 2 and 30 <= len(s) <= 31 for s in obj.sequences)


def test_cli_train_and_track(tmp_path, capsys):
    rec = tmp_path / "obj.h5"
    save_recording(record_object_motion(n_sequences=3, length_range=(30, 30), seed=0), rec)
    assert (
        main(
            [
                "train",
                "ctrnn",
                "--recording",
                "self-motion",
                "--epochs",
                "300",
                "--out",
                str(tmp_path / "m" / "self_motion"),
            ]
        )
        == 0
    )
    assert (
        main(
            [
                "train",
                "ctrnn",
                "--data",
                str(rec),
                "--epochs",
                "5",
                "--out",
                str(tmp_path / "m" / "feature"),
            ]
        )
        == 0
    )
    capsys.readouterr()
    assert (
        main(
            [
                "p3",
                "track",
                "--models",
                str(tmp_path / "m"),
                "--out",
                str(tmp_path / "o"),
                "--scenario",
                "switch",
                "--json",
            ]
        )
        == 0
    )
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["n_steps"] == 80
    assert (tmp_path / "o" / "episode.npz").is_file()
    assert (
        main(["p3", "track", "--models", str(tmp_path / "nothing"), "--out", str(tmp_path / "o2")])
        == 2
    )


@pytest.mark.slow
def test_tiny_scale_experiments_run_end_to_end(tmp_path):
    import anticipation.experiments.p3.fig4  # noqa: F401
    import anticipation.experiments.p3.fig5  # noqa: F401
    import anticipation.experiments.p3.fig6  # noqa: F401
    import anticipation.experiments.p3.fig7  # noqa: F401
    import anticipation.experiments.p3.fig8  # noqa: F401

    ctx = RunContext(tmp_path, scale="tiny", seed=0)
    results = {
        i: registered()[i].run(ctx).to_json()
        for i in ("p3.fig4", "p3.fig5", "p3.fig6", "p3.fig7", "p3.fig8")
    }
    for r in results.values():
        for f in r["figures"]:
            assert (tmp_path / f["path"]).is_file()
    assert results["p3.fig4"]["values"]["n_jumps"] == P.sizes("tiny")["jumps_per_trial"]
    assert results["p3.fig8"]["targets"][0]["measured"]["trials"] == 2
    # issue 14: Fig. 8 targets the rise and the fall; Fig. 7 each baseline; Fig. 4 also the
    # untaught jumps, whose residuals come from trials of their own
    assert [t["target"].split(" (")[0] for t in results["p3.fig8"]["targets"]] == [
        "evasion raises the visual error",
        "tracking brings it down again",
    ]
    fig7 = results["p3.fig7"]
    assert len(fig7["targets"]) == 3 and set(fig7["values"]["reappear_error"]) == {
        "predict",
        "literal",
        "hold",
        "velocity",
        "stop",
    }
    fig4 = results["p3.fig4"]["values"]
    assert len(results["p3.fig4"]["targets"]) == 2
    assert len(fig4["residuals_untaught_jumps"]) == fig4["n_jumps"]
    assert fig4["residuals_untaught_jumps"] != fig4["residuals"]
    assert all(0.0 < b < 0.1 for b in fig4["residual_bound_by_step_size"])
    # the same seed gives the same numbers (cached stages are rebuilt in a fresh directory)
    again = registered()["p3.fig4"].run(RunContext(tmp_path / "again", scale="tiny", seed=0))
    assert again.values["residuals"] == results["p3.fig4"]["values"]["residuals"]


def test_p3_config_per_scale_matches_the_sizes():
    from anticipation.errors import ConfigError
    from anticipation.experiments.p3 import P3Config
    from anticipation.experiments.p3.fig6 import Fig6Config

    for scale in ("tiny", "quick", "paper"):
        cfg = P3Config.for_scale(scale)
        assert cfg.scale == scale
        assert {k: v for k, v in cfg.to_json().items() if k != "scale"} == P.sizes(scale)
    assert Fig6Config.for_scale("paper").horizons == (1, 2, 3, 15)
    with pytest.raises(ConfigError, match="scale 'huge'; allowed: one of"):
        P3Config.for_scale("huge")
    with pytest.raises(ConfigError, match="P3 pipeline: scale 'huge' unknown"):
        P.sizes("huge")


@pytest.fixture(scope="module")
def small_models(tmp_path_factory):
    from anticipation.models.ctrnn import CTRNN

    root = tmp_path_factory.mktemp("p3m")
    sm = record_self_motion(n_samples=5, seed=0)
    obj = record_object_motion(n_sequences=3, length_range=(30, 30), seed=0)
    CTRNN(n_epochs=30, seed=0, progress=False).fit(sm.sequences).save(root / "self_motion")
    CTRNN(n_epochs=5, closed_loop=0.0, seed=0, progress=False).fit(obj.sequences).save(
        root / "feature"
    )
    return P.P3Models.load(root)


def test_world_episode_is_the_library_loop_plus_ground_truth(small_models):
    from anticipation.simulate import tracking

    motion, sheet, _ = P.occlusion_setup(np.random.default_rng(3))
    log = P.run_episode(small_models, motion, 12, seed=5, sheet=sheet)
    assert list(log) == [*tracking.LOG_KEYS, "v_true", "e_obs", "e_true"]
    assert log["v_true"].shape == (12, 2)
    np.testing.assert_array_equal(log["e_true"], P.true_errors(log["v_true"]))
    # the loop alone, on the same simulated head, gives the same observations and commands
    head = P.SimulatedHead(12, 5, {"motion": motion, "sheet": sheet})
    alone = tracking.run_episode(small_models, head, 12)
    for k in (*tracking.LOG_KEYS, "e_obs"):
        np.testing.assert_array_equal(alone[k], log[k])
    assert len(head.truth) == 13  # after the reset and after each of the 12 commands


def test_true_errors_are_two_behind_the_camera():
    v = np.array([[0.5, 0.5], [0.8, 0.9], [np.nan, np.nan]])
    np.testing.assert_allclose(P.true_errors(v), [0.0, 0.5, 2.0])


def test_fig8_targets_on_made_up_errors():
    from anticipation.experiments.p3 import fig8

    cfg = fig8.Fig8Config.for_scale("tiny")
    measured = {
        "e_switch": np.array([0.05, 0.05]),
        "e_peak": np.array([0.30, 0.30]),
        "e_back": np.array([0.28, 0.28]),
        "e_end": np.array([0.04, 0.27]),  # the second trial does not come back
        "e_true_first": [],
    }
    rise, fall = fig8.result(cfg, measured, []).targets
    assert rise.meets and rise.measured == {"rises": 2, "trials": 2}
    assert not fall.meets and fall.measured == {"falls": 1, "trials": 2}
