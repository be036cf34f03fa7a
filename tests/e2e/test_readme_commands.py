"""The README's commands, run as written, in order, at tiny scale (issue 19).

The code blocks are parsed from README.md; each line is one ``anticipation`` command: "The other
commands", then the transport model's block ("Beyond Eq. 1", on the files the first block
made) and ``drive`` ("Acting on imagination"). Only what a test must change is changed:
``--scale tiny`` for every command that takes a scale (the README documents it), fewer epochs,
images and drive steps, and ``rec.bag`` (a recording of the reader's own robot) becomes a small
ROS 1 bag written here with ``rosbags``, of camera frames the simulator renders. ``reproduce``
is only parsed (``tests/e2e/test_reproduce_tiny.py`` runs it). Scene paths are the README's own,
relative to the repository root; the commands run in a temporary directory, in process (one
torch import, not twenty).
"""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import numpy as np
import pytest

from anticipation.cli import main

ROOT = Path(__file__).resolve().parents[2]
SECTION = "## The other commands"
LATER_SECTIONS = ("## Beyond Eq. 1", "## Acting on imagination")
"""Sections whose first ``bash`` block runs after :data:`SECTION`'s, on the files it made."""
ONLY_PARSED = ("reproduce",)
TAKES_SCALE = ("collect", "train")
# fewer than the tiny recipes' epochs and images (documented options): seconds, not a minute
TINY = {
    ("train", "forward"): ["--epochs", "3"],
    ("train", "denoiser"): ["--max-images", "60"],
    ("train", "ctrnn"): ["--epochs", "20"],  # the tiny recipe's 1 500 self-motion epochs: ~30 s
    ("drive",): ["--max-steps", "3"],  # one re-planning cycle of three commands
}


def readme_commands(section: str = SECTION) -> list[list[str]]:
    """The argument lists of the section's first ``bash`` block, comments removed."""
    text = (ROOT / "README.md").read_text("utf-8")
    section = text[text.index(section) :]
    block = re.search(r"```bash\n(.*?)```", section, re.S).group(1)
    commands = []
    for line in block.splitlines():
        words = shlex.split(line, comments=True)
        if words:
            assert words[0] == "anticipation", line
            commands.append(words[1:])
    return commands


def write_bag(path: Path) -> None:
    """A ROS 1 bag: simulated 240 x 240 camera frames at 10 Hz and Twist commands at 5 Hz."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    from anticipation.explore.rosbag import W_EFF
    from anticipation.world.pioneer import PioneerWorld
    from anticipation.world.scene import load_scene, shipped_scene_paths

    world = PioneerWorld(load_scene(shipped_scene_paths("p1-train")[0]), seed=0)
    ts = get_typestore(Stores.ROS1_NOETIC)
    T = ts.types
    schedule = [(50.0, 50.0)] * 5 + [(-30.0, 30.0)] * 5 + [(20.0, 50.0)] * 5  # per second
    t0 = 1_700_000_000
    with Writer(path) as writer:
        c_img = writer.add_connection("/omni/image", "sensor_msgs/msg/Image", typestore=ts)
        c_cmd = writer.add_connection("/cmd_vel", "geometry_msgs/msg/Twist", typestore=ts)
        for second, (vl, vr) in enumerate(schedule):
            frame = world.observe()
            world.step(vl, vr, dt=1.0)
            for k in range(10):
                t = second + k / 10
                ns = int(round((t0 + t) * 1e9))
                stamp = T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
                header = T["std_msgs/msg/Header"](seq=second * 10 + k, stamp=stamp, frame_id="cam")
                img = T["sensor_msgs/msg/Image"](
                    header=header,
                    height=240,
                    width=240,
                    encoding="rgb8",
                    is_bigendian=0,
                    step=720,
                    data=frame.reshape(-1),
                )
                writer.write(c_img, ns, ts.serialize_ros1(img, "sensor_msgs/msg/Image"))
                if k % 2 == 0:
                    v3 = T["geometry_msgs/msg/Vector3"]
                    lin = v3(x=(vl + vr) / 2000.0, y=0.0, z=0.0)
                    ang = v3(x=0.0, y=0.0, z=(vr - vl) / 1000.0 / W_EFF)
                    msg = T["geometry_msgs/msg/Twist"](linear=lin, angular=ang)
                    ns_cmd = ns + 10_000_000
                    writer.write(c_cmd, ns_cmd, ts.serialize_ros1(msg, "geometry_msgs/msg/Twist"))


def tiny(argv: list[str], root: Path) -> list[str]:
    """``argv`` at tiny scale (and :data:`TINY`), with the README's repository paths absolute."""
    out = [str(root / a) if a.startswith("src/anticipation/") else a for a in argv]
    if argv[0] in TAKES_SCALE:
        if "--scale" in out:
            out[out.index("--scale") + 1] = "tiny"
        else:
            out += ["--scale", "tiny"]
    out += TINY.get(tuple(argv[:2]), TINY.get(tuple(argv[:1]), []))
    if argv[0] == "collect":
        out.append("--quiet")
    return out


def all_commands() -> list[list[str]]:
    """:data:`SECTION`'s commands, then those of :data:`LATER_SECTIONS`, in README order."""
    return [argv for s in (SECTION, *LATER_SECTIONS) for argv in readme_commands(s)]


def test_readme_block_is_runnable_as_written():
    commands = readme_commands()
    assert len(commands) >= 15
    for argv in all_commands():
        for a in argv:
            assert "|" not in a, f"{a!r}: a placeholder of choices, not runnable as written"
            assert not (Path(a).suffix and Path(a).stem.isupper()), f"{a!r}: a placeholder"
            if a.startswith("src/anticipation/"):
                assert (ROOT / a).is_file(), a
    # what p3 track needs is trained before it, under the names it reads
    track = next(a for a in commands if a[:2] == ["p3", "track"])
    models = track[track.index("--models") + 1]
    outs = [a[a.index("--out") + 1] for a in commands if a[:2] == ["train", "ctrnn"]]
    assert sorted(outs) == [f"{models}/feature", f"{models}/self_motion"]


def test_no_two_readme_commands_write_the_same_output():
    outs = [a[a.index("--out") + 1] for a in all_commands() if "--out" in a and "--force" not in a]
    assert len(outs) == len(set(outs)), outs


def test_the_transport_comment_gives_the_default_scale_epochs():
    from anticipation.cli import _recipes as R

    line = next(
        line
        for line in (ROOT / "README.md").read_text("utf-8").splitlines()
        if line.startswith("anticipation train forward --model transport")
    )
    quick, paper = (R.forward_recipe("transport", s)["epochs"] for s in ("quick", "paper"))
    assert f"# {quick} epochs (--scale paper: {paper})" in line


@pytest.mark.slow
def test_readme_commands_run_in_order(tmp_path, monkeypatch, capsys):
    from anticipation.cli import build_parser

    monkeypatch.chdir(tmp_path)
    write_bag(tmp_path / "rec.bag")
    for argv in all_commands():
        args = tiny(argv, ROOT)
        if argv[0] in ONLY_PARSED:
            assert build_parser().parse_args(args).handler is not None
            continue
        rc = main(args)
        captured = capsys.readouterr()
        assert rc == 0, f"anticipation {shlex.join(args)}: {captured.err[-2000:]}"
        if argv[0] == "train":
            assert "expected about" in captured.err and "an estimate" in captured.err
        if "--json" in argv and argv[0] != "drive":
            out = json.loads(captured.out.strip().splitlines()[-1])
            assert "verdict" in out and isinstance(out["warnings"], list)
            if argv[0] == "judge" and argv[1] != "center":
                assert out["decided"] or out["reason"].startswith("undecided: no stop")
        if argv[:2] in (["judge", "center"], ["plan", "goal"]):
            # the tiny recipe's sector model (100 epochs) predicts the circle well enough
            assert "warning" not in captured.err, captured.err
        if argv[:2] == ["plan", "goal"]:
            assert re.search(r"with [1-9]\d* link", captured.out), captured.out
        if argv[:2] == ["p3", "track"]:
            # 20 epochs: the feature predictor is worse than "cup where last seen"
            assert "anticipation: warning: p3-models/feature: the feature predictor" in (
                captured.err
            )
    assert (tmp_path / "p3-run" / "episode.npz").is_file()
    assert (tmp_path / "models" / "denoiser" / "manifest.json").is_file()
    assert np.load(tmp_path / "p3-run" / "episode.npz")["joints"].ndim == 2
    manifest = json.loads((tmp_path / "models-transport" / "forward" / "manifest.json").read_text())
    assert manifest["kind"] == "transport"
    summary = json.loads((tmp_path / "drive-run" / "summary.json").read_text())
    assert summary["task"] == "pass" and summary["steps"] <= 3
    assert isinstance(summary["warnings"], list)
