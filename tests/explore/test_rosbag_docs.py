"""docs/real-robot.md's commands, run as written on a small bag written with ``rosbags``."""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

from test_rosbag_real import write_bag

from anticipation.cli import main
from anticipation.explore.dataset import load_dataset

DOC = Path(__file__).resolve().parents[2] / "docs" / "real-robot.md"


def doc_commands(section: str = "## 3. Import") -> list[list[str]]:
    """The argument lists of the ``bash`` block in ``section`` of the page."""
    text = DOC.read_text("utf-8")
    part = text[text.index(section) :]
    block = re.search(r"```bash\n(.*?)```", part, re.S).group(1)
    commands = [shlex.split(line, comments=True) for line in block.splitlines()]
    assert all(c[0] == "anticipation" for c in commands if c)
    return [c[1:] for c in commands if c]


def test_documented_import_runs_as_written(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    # 120 x 160 frames, the mirror at (90.5, 56) with a 48 px rim; /odom measures the speeds
    write_bag(
        Path("rec"),
        size=(120, 160),
        disc=(90.5, 56.0, 48.0),
        image_topic="/omni/image",
        executed="odom",
        cam_hz=5.0,
        moving_brick=True,  # frames that differ: the page's train command needs them
    )
    commands = doc_commands()
    assert [c[0] for c in commands] == ["calibrate-mirror", "import-bag", "import-bag"]
    for argv in commands:
        rc = main([*argv, "--quiet"] if argv[0] == "import-bag" else argv)
        captured = capsys.readouterr()
        assert rc == 0, f"{shlex.join(argv)}: {captured.err}"
        assert "warning" not in captured.err
        json.loads(captured.out.strip().splitlines()[-1])
    cal = json.loads(Path("camera.json").read_text())
    assert abs(cal["center_px"][0] - 90.5) < 0.5 and abs(cal["mirror_radius_px"] - 48) < 1
    real = load_dataset("real.h5")
    assert real.frames.shape[1:] == (40, 40) and real.n_patterns == 4
    assert real.metadata["source"]["executed"] == "measured"
    assert real.metadata["camera_geometry"]["robot_center_px"] == [90.5, 60.0]
    sectors = load_dataset("real-sectors.h5")
    assert sectors.frames.shape[1:] == (10,)
    assert sectors.metadata["pairing"]["cmd_tolerance_mm_s"] == 5.0
    # the page's "then train as the simulated ones do" command, at tiny scale and 2 epochs
    (train,) = re.findall(r"`anticipation (train forward [^`]*)`", DOC.read_text("utf-8"))
    assert main([*shlex.split(train), "--scale", "tiny", "--epochs", "2"]) == 0
    capsys.readouterr()
    assert Path("models/real-forward/manifest.json").is_file()


def test_the_first_block_is_the_import_blocks_first_command():
    first = doc_commands("## 2. Camera geometry")
    assert first == doc_commands()[:1]


def test_the_cli_type_store_names_are_the_readers():
    from rosbags.typesys import Stores

    from anticipation.cli import explore
    from anticipation.explore._bag_read import TYPESTORES

    assert explore.TYPESTORES == TYPESTORES
    assert set(TYPESTORES) <= {s.value for s in Stores}
