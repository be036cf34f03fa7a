"""The ``collect`` and ``import-bag`` commands and the summary figure."""

from __future__ import annotations

import json

import numpy as np
import pytest

from anticipation.cli import main
from anticipation.explore.dataset import Dataset, load_dataset, new_metadata
from anticipation.explore.summary import sequence_lengths, summary_figure, velocity_histogram


def test_velocity_histogram_and_sequence_lengths():
    commands = np.array([[20, 40], [20, 40], [0, 0], [-60, 60], [60, 60]], np.float32)
    ds = Dataset(
        frames=np.zeros((4, 10), np.float32),
        frame_pose=np.zeros((4, 3)),
        src=np.array([0, 1, 2, 2, 3], np.int64),
        dst=np.array([1, 2, 2, 3, 0], np.int64),
        commands=commands,
        executed=commands.copy(),
        sequence=np.array([0, 0, 1, 1, 2], np.int64),
        step=np.array([1, 2, 0, 2, 1], np.int64),
        metadata=new_metadata("p2-train", 0),
    )
    counts, speeds = velocity_histogram(ds)
    assert speeds.tolist() == [-60, -40, -20, 0, 20, 40, 60]
    assert counts.sum() == 4  # the zero-velocity pattern is left out
    assert counts[5, 4] == 2  # v_R = 40 (row), v_L = 20 (column)
    assert counts[6, 0] == 1 and counts[6, 6] == 1
    assert sequence_lengths(ds).tolist() == [2, 1, 1]


def test_collect_command_writes_dataset_and_figure(tmp_path, capsys):
    out, fig = tmp_path / "p2test.h5", tmp_path / "p2test.png"
    rc = main(
        [
            "collect",
            "p2-test",
            "--scale",
            "tiny",
            "--seed",
            "3",
            "--out",
            str(out),
            "--figure",
            str(fig),
            "--quiet",
        ]
    )
    assert rc == 0
    report = json.loads(capsys.readouterr().out)
    ds = load_dataset(out)
    assert report["patterns"] == ds.n_patterns == 6 * 7
    assert report["hash"] == ds.content_hash
    assert fig.stat().st_size > 10_000 and fig.read_bytes()[:4] == b"\x89PNG"
    assert not (tmp_path / "p2test.h5.partial").exists()


def test_collect_command_reports_bad_input(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["collect", "p7", "--out", str(tmp_path / "x.h5")])
    assert "invalid choice: 'p7'" in capsys.readouterr().err


def test_import_bag_command(tmp_path, capsys):
    from test_rosbag import _write_bag

    bag = tmp_path / "rec"
    _write_bag(bag, 2)
    out = tmp_path / "bag.h5"
    rc = main(
        [
            "import-bag",
            str(bag),
            "--image-topic",
            "/cam",
            "--cmd-topic",
            "/cmd",
            "--out",
            str(out),
            "--kind",
            "sectors",
            "--zero-velocity",
            "--quiet",
        ]
    )
    # the synthetic 8x6 frames are not the simulated camera's and no geometry is given: a clear
    # error at the first image, exit 2
    assert rc == 2
    assert "first image is 6 x 8" in capsys.readouterr().err
    assert not out.exists()
    rc = main(
        ["import-bag", str(bag), "--image-topic", "/nope", "--cmd-topic", "/cmd", "--out", str(out)]
    )
    assert rc == 2 and "topic '/nope' not in the bag" in capsys.readouterr().err


def test_summary_figure_of_a_retina_dataset(tmp_path):
    g = np.random.default_rng(0)
    ds = Dataset(
        frames=g.random((5, 40, 40), dtype=np.float32),
        frame_pose=np.zeros((5, 3)),
        src=np.array([0, 0, 1, 2], np.int64),
        dst=np.array([0, 1, 2, 3], np.int64),
        commands=np.array([[0, 0], [20, 20], [20, 20], [-40, 20]], np.float32),
        executed=np.zeros((4, 2), np.float32),
        sequence=np.array([0, 0, 0, 1], np.int64),
        step=np.array([0, 2, 3, 2], np.int64),
        metadata=new_metadata("p1", 1, params={"scale": "tiny"}),
    )
    path = summary_figure(ds, tmp_path / "s.png", n_samples=3)
    assert path.read_bytes()[:4] == b"\x89PNG"
