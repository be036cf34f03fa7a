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
