"""Bag import on recordings as a real robot writes them (issue 18), each bag written by ``rosbags``.

The frames are a camera's: a bright mirror disc (grey floor, a red brick) off the image centre,
black around it, in sizes other than the simulator's 240 x 240.
"""

from __future__ import annotations

import functools
import json
import sqlite3
import tracemalloc
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import Writer
from rosbags.typesys import Stores, get_typestore

from anticipation.cli import main
from anticipation.errors import ImportBagError
from anticipation.explore.dataset import load_dataset
from anticipation.explore.rosbag import W_EFF, CameraGeometry, import_bag, read_bag_pairs
from anticipation.explore.rosbag_mirror import estimate_mirror, fit_mirror_rim

T0 = 1_700_000_000
SIZE = (60, 80)  # height, width
DISC = (45.5, 28.0, 24.0)  # u, v, radius: off the image centre
GEOMETRY = CameraGeometry.build(center_px=DISC[:2], mirror_radius_px=DISC[2])


@functools.lru_cache(maxsize=16)
def _frame(i: int, size: tuple, disc: tuple, red: bool, moving: bool = False) -> np.ndarray:
    return frame(i, size, disc, red, moving)


def frame(i: int, size=SIZE, disc=DISC, red: bool = True, moving: bool = False) -> np.ndarray:
    """A camera frame: black outside the mirror disc, grey floor inside, a red brick ahead.

    ``moving``: the brick lies ``i`` tenths of the radius to the right (frames that differ, as
    training needs); else it stays ahead."""
    h, w = size
    u0, v0, r = disc
    vv, uu = np.mgrid[0:h, 0:w]
    img = np.zeros((h, w, 3), np.uint8)
    inside = np.hypot(uu - u0, vv - v0) <= r
    img[inside] = 150 + (i % 7)
    if red:
        shift = i * r / 10 if moving else 0.0
        brick = inside & (np.abs(uu - u0 - shift) < r / 4) & (vv < v0 - r / 2)
        img[brick] = (200, 30, 30)
    return img


def twist(T, vl: float, vr: float, w_eff: float = W_EFF):
    v3 = T["geometry_msgs/msg/Vector3"]
    return T["geometry_msgs/msg/Twist"](
        linear=v3(x=(vl + vr) / 2000.0, y=0.0, z=0.0),
        angular=v3(x=0.0, y=0.0, z=(vr - vl) / 1000.0 / w_eff),
    )


def write_bag(
    path: Path,
    *,
    seconds: float = 12.0,
    cam_hz: float = 5.0,
    size=SIZE,
    disc=DISC,
    encoding: str = "rgb8",
    red: bool = True,
    cmd=lambda t: (50.0, 50.0) if t < 6 else (-30.0, 30.0),
    cmd_hz: float = 5.0,
    header_offset_s: float = 0.0,
    executed: str | None = None,
    w_eff: float = W_EFF,
    corrupt_image: int | None = None,
    image_topic: str = "/cam",
    moving_brick: bool = False,
) -> Path:
    """A ROS 2 bag: ``/cam`` images, ``/cmd_vel`` Twists (``cmd(t)`` None: nothing sent) and
    optionally ``/odom`` (Odometry) or ``/joint_states`` (JointState) of the commanded speeds."""
    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    events = [(k / cam_hz, "img", k) for k in range(int(seconds * cam_hz) + 1)]
    events += [(k / cmd_hz + 0.01, "cmd", k) for k in range(int(seconds * cmd_hz))]
    if executed:
        events += [(k / 20 + 0.02, "ex", k) for k in range(int(seconds * 20))]
    with Writer(path, version=9) as w:
        c_img = w.add_connection(image_topic, "sensor_msgs/msg/Image", typestore=ts)
        c_cmd = w.add_connection("/cmd_vel", "geometry_msgs/msg/Twist", typestore=ts)
        ex_type = {"odom": "nav_msgs/msg/Odometry", "joints": "sensor_msgs/msg/JointState"}
        ex_topic = {"odom": "/odom", "joints": "/joint_states"}
        if executed:
            c_ex = w.add_connection(ex_topic[executed], ex_type[executed], typestore=ts)
        for t, what, k in sorted(events):
            ns = int(round((T0 + t) * 1e9))
            hs = ns + int(round(header_offset_s * 1e9))
            stamp = T["builtin_interfaces/msg/Time"](sec=hs // 10**9, nanosec=hs % 10**9)
            header = T["std_msgs/msg/Header"](stamp=stamp, frame_id="cam")
            if what == "img":
                if k == corrupt_image:
                    w.write(c_img, ns, b"\x00\x01\x00\x00\x07")
                    continue
                img = _frame(k % 7, tuple(size), tuple(disc), red, moving_brick)
                ch = 3
                if encoding == "mono8":  # grey level: the brick is dark (87), the floor 150
                    img, ch = img.mean(axis=2, keepdims=True).astype(np.uint8), 1
                msg = T["sensor_msgs/msg/Image"](
                    header=header,
                    height=size[0],
                    width=size[1],
                    encoding=encoding,
                    is_bigendian=0,
                    step=size[1] * ch,
                    data=img.reshape(-1),
                )
                w.write(c_img, ns, ts.serialize_cdr(msg, "sensor_msgs/msg/Image"))
                continue
            speeds = cmd(t)
            if speeds is None:
                continue
            vl, vr = speeds
            if what == "cmd":
                msg = twist(T, vl, vr, w_eff)
                w.write(c_cmd, ns, ts.serialize_cdr(msg, "geometry_msgs/msg/Twist"))
            elif executed == "odom":
                cov = np.zeros(36)
                pose = T["geometry_msgs/msg/PoseWithCovariance"](
                    pose=T["geometry_msgs/msg/Pose"](
                        position=T["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
                        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
                    ),
                    covariance=cov,
                )
                tw = T["geometry_msgs/msg/TwistWithCovariance"](
                    twist=twist(T, vl + 3.0, vr + 3.0, w_eff), covariance=cov
                )
                msg = T["nav_msgs/msg/Odometry"](
                    header=header, child_frame_id="base", pose=pose, twist=tw
                )
                w.write(c_ex, ns, ts.serialize_cdr(msg, ex_type["odom"]))
            else:
                rad = 0.1075 * 1000.0  # rad/s -> mm/s at the default wheel radius
                vel = np.array([vl / rad, vl / rad, vr / rad, vr / rad, 9.0])
                msg = T["sensor_msgs/msg/JointState"](
                    header=header,
                    name=["front_left", "rear_left", "front_right", "rear_right", "pan"],
                    position=np.zeros(5),
                    velocity=vel,
                    effort=np.zeros(0),
                )
                w.write(c_ex, ns, ts.serialize_cdr(msg, ex_type["joints"]))
    return path


def strip_type_definitions(bag: Path) -> None:
    """Make a bag look like ROS 2 Humble's sqlite3 bags: no message definitions, version 5."""
    db = next(bag.glob("*.db3"))
    with sqlite3.connect(db) as con:
        con.execute("DROP TABLE message_definitions")
        con.execute("DROP TABLE schema")
        con.execute("ALTER TABLE topics DROP COLUMN type_description_hash")
    meta = bag / "metadata.yaml"
    info = yaml.safe_load(meta.read_text())
    info["rosbag2_bagfile_information"]["version"] = 5
    for topic in info["rosbag2_bagfile_information"]["topics_with_message_count"]:
        del topic["topic_metadata"]["type_description_hash"]
    meta.write_text(yaml.safe_dump(info))


def imported(tmp_path: Path, bag: Path, **kw):
    """Import quietly (``sectors`` kind by default), return the dataset and the warnings."""
    kw.setdefault("kind", "sectors")
    kw.setdefault("geometry", GEOMETRY)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = import_bag(bag, "/cam", "/cmd_vel", tmp_path / "ds.h5", progress=False, **kw)
    ds = load_dataset(out)
    (tmp_path / "ds.h5").unlink()
    return ds, [str(w.message) for w in caught]


# ------------------------------------------------------------------------------ camera geometry


def test_other_camera_size_is_refused_at_the_first_image_before_the_rest(tmp_path):
    # message 3 is corrupt: the geometry error must come first, i.e. before it is read
    bag = write_bag(tmp_path / "rec", corrupt_image=3)
    with pytest.raises(ImportBagError, match=r"first image is 60 x 80 .* no camera geometry"):
        import_bag(bag, "/cam", "/cmd_vel", tmp_path / "d.h5", progress=False)
    bad = CameraGeometry.build(center_px=(90.0, 28.0), mirror_radius_px=20.0)
    with pytest.raises(ImportBagError, match=r"center_px = \(90, 28\) lies outside the first"):
        import_bag(bag, "/cam", "/cmd_vel", tmp_path / "d.h5", geometry=bad, progress=False)
    other = CameraGeometry.build(center_px=DISC[:2], mirror_radius_px=24.0, image_size=[480, 640])
    with pytest.raises(ImportBagError, match="measured on 480 x 640"):
        import_bag(bag, "/cam", "/cmd_vel", tmp_path / "d.h5", geometry=other, progress=False)
    beyond = CameraGeometry.build(center_px=DISC[:2], mirror_radius_px=24.0, radial_range_px=30)
    with pytest.raises(ImportBagError, match="radial_range_px = 30 reaches beyond"):
        import_bag(bag, "/cam", "/cmd_vel", tmp_path / "d.h5", geometry=beyond, progress=False)
    with pytest.raises(ImportBagError, match=r"topic '/cam', message 3 .* do not match the type"):
        import_bag(bag, "/cam", "/cmd_vel", tmp_path / "d.h5", geometry=GEOMETRY, progress=False)
    assert not (tmp_path / "d.h5").exists()


@pytest.mark.parametrize("kind", ["retina", "sectors"])
def test_geometry_is_used_and_recorded(tmp_path, kind):
    bag = write_bag(tmp_path / "rec")
    ds, caught = imported(tmp_path, bag, kind=kind)
    assert caught == []
    geo = ds.metadata["camera_geometry"]
    assert geo["center_px"] == [45.5, 28.0] and geo["mirror_radius_px"] == 24.0
    assert geo["robot_center_px"] == [45.5, 28.0]
    assert geo["radial_range_px"] == pytest.approx(0.5625 * 24.0, abs=0.01)
    assert ds.metadata["image_size"] == [60, 80]
    if kind == "sectors":  # the brick straight ahead, r/2..r above the centre: front sector
        assert np.all(ds.frames[:, 0] < 14) and np.all(ds.frames[:, 5] > 20)
    else:
        assert ds.frames.max() == 1.0  # the brick reads black
    # 0-6 s forward, 6-12 s turning: frames at 2, 4, 6 and 8, 10, 12 s (after 2 s settle)
    assert ds.n_frames == 6 and ds.commands.tolist() == [[50, 50]] * 2 + [[-30, 30]] * 2


def test_metadata_records_what_was_used(tmp_path):
    bag = write_bag(tmp_path / "rec")
    ds, _ = imported(tmp_path, bag, w_eff=0.5, cmd_tolerance_mm_s=2.0, cmd_timeout_s=0.7)
    m = ds.metadata
    assert m["speeds"]["w_eff_m"] == 0.5
    assert m["pairing"]["cmd_tolerance_mm_s"] == 2.0 and m["pairing"]["cmd_timeout_s"] == 0.7
    assert m["source"]["image_topic"] == "/cam" and m["source"]["cmd_topic"] == "/cmd_vel"
    assert m["source"]["topic_types"]["/cmd_vel"] == "geometry_msgs/msg/Twist"
    assert m["start_time_ns"] == T0 * 10**9
    assert m["start_time_utc"].startswith("2023-11-14T22:13:20")
    assert m["clock"]["clock"] == "header stamps"
    json.dumps(m)


def test_w_eff_converts_twists(tmp_path):
    bag = write_bag(tmp_path / "rec", w_eff=0.4)
    pairs = read_bag_pairs(bag, "/cam", "/cmd_vel", w_eff=0.4)
    np.testing.assert_allclose(pairs.commands[-1], [-30, 30], atol=1e-3)
    pairs = read_bag_pairs(bag, "/cam", "/cmd_vel")  # the Pioneer's 0.588 m: wrong here
    np.testing.assert_allclose(pairs.commands[-1], [-44.1, 44.1], atol=1e-3)


def test_mirror_estimate_finds_the_rim(tmp_path):
    fit = fit_mirror_rim(frame(0, (480, 640), (350.5, 230.0, 200.0)).mean(axis=2))
    assert fit.center_px == pytest.approx((350.5, 230.0), abs=0.3)
    assert fit.radius_px == pytest.approx(200.0, abs=0.7)
    cut = fit_mirror_rim(frame(0, (200, 200), (100.0, 130.0, 90.0)).mean(axis=2))  # cut off
    assert cut.center_px == pytest.approx((100.0, 130.0), abs=0.5)
    assert cut.radius_px == pytest.approx(90.0, abs=0.7)
    with pytest.raises(ImportBagError, match="no bright mirror disc"):
        fit_mirror_rim(np.zeros((50, 50)))


def test_mirror_estimate_of_the_simulated_camera():
    from anticipation.world.omnicam import OmniCamera
    from anticipation.world.pioneer import PioneerWorld
    from anticipation.world.scene import load_shipped

    cam = OmniCamera()
    world = PioneerWorld(load_shipped("p2-circle/circle"), camera=cam, seed=0)
    fit = fit_mirror_rim(world.observe().astype(float).mean(axis=2))
    assert fit.center_px == pytest.approx(cam.center_px, abs=0.5)
    assert fit.radius_px == pytest.approx(116.6, abs=1.0)


def test_calibrate_mirror_command_writes_the_camera_file(tmp_path, capsys):
    bag = write_bag(tmp_path / "rec", size=(120, 160), disc=(90.5, 56.0, 48.0))
    cal = estimate_mirror(bag, "/cam", frames=5)
    assert cal["center_px"] == pytest.approx([90.5, 56.0], abs=0.3)
    assert cal["mirror_radius_px"] == pytest.approx(48.0, abs=0.7)
    out = tmp_path / "camera.json"
    assert main(["calibrate-mirror", str(bag), "--image-topic", "/cam", "--out", str(out)]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert json.loads(out.read_text()) == printed and printed["image_size"] == [120, 160]
    rc = main(
        ["import-bag", str(bag), "--image-topic", "/cam", "--cmd-topic", "/cmd_vel", "--quiet"]
        + ["--out", str(tmp_path / "d.h5"), "--camera", str(out), "--robot-center", "90.5,60"]
    )
    assert rc == 0, capsys.readouterr().err
    geo = load_dataset(tmp_path / "d.h5").metadata["camera_geometry"]
    assert geo["robot_center_px"] == [90.5, 60.0] and geo["source"] == str(out)


# ------------------------------------------------------------------------------ mono8 cameras


def test_mono8_is_refused_or_read_for_darkness(tmp_path):
    bag = write_bag(tmp_path / "rec", encoding="mono8")
    with pytest.raises(ImportBagError, match="camera is grey .* --obstacle dark"):
        imported(tmp_path, bag)
    ds, caught = imported(tmp_path, bag, obstacle="dark", dark_level=140.0)
    assert caught == [] and np.all(ds.frames[:, 0] < 14)  # the dark brick, ahead
    assert ds.metadata["obstacle"] == {"measure": "dark", "dark_level": 140.0}
    ds, caught = imported(tmp_path, bag, obstacle="dark", dark_level=60.0)  # nothing that dark
    assert any("every one of the 6 frames is empty" in c for c in caught)


def test_every_frame_empty_warns(tmp_path):
    bag = write_bag(tmp_path / "rec", red=False)
    ds, caught = imported(tmp_path, bag)
    assert any("every one of the 6 frames is empty" in c for c in caught)


# ------------------------------------------------------------------------------ type stores


def test_humble_bag_without_type_definitions_reads_with_a_default_store(tmp_path):
    bag = write_bag(tmp_path / "rec")
    strip_type_definitions(bag)
    from rosbags.highlevel import AnyReader, AnyReaderError

    with pytest.raises(AnyReaderError, match="no type definitions"), AnyReader([bag]):
        pass
    assert read_bag_pairs(bag, "/cam", "/cmd_vel").step.size == 4
    pairs = read_bag_pairs(bag, "/cam", "/cmd_vel", typestore="ros2_foxy")
    assert pairs.info["source"]["typestore_if_no_definitions"] == "ros2_foxy"
    with pytest.raises(ImportBagError, match="'typestore' = 'ros3'"):
        read_bag_pairs(bag, "/cam", "/cmd_vel", typestore="ros3")


# ------------------------------------------------------------------------------ commands


def test_command_gap_ends_the_sequence(tmp_path):
    # one 12 s forward drive whose commands stop for 4 s (3-7 s): the robot's watchdog stops it
    bag = write_bag(
        tmp_path / "rec", cmd=lambda t: None if 3 <= t < 7 else (50.0, 50.0), seconds=14
    )
    held = read_bag_pairs(bag, "/cam", "/cmd_vel", cmd_timeout_s=0)
    # holding the last command: patterns 2-4, 4-6, ... 12-14 s, spanning the standstill
    assert held.step.size == 6 and held.sequence.max() == 0
    fresh = read_bag_pairs(bag, "/cam", "/cmd_vel")
    t = fresh.frame_times_s
    spans = list(zip(t[fresh.src], t[fresh.dst], strict=True))
    assert all(not (a < 7 and b > 3) for a, b in spans), spans  # nothing across the gap
    assert fresh.sequence.tolist() == [1, 1] and fresh.step.size == 2  # 9-11, 11-13 s


def test_varying_commands_segment_by_tolerance_and_keep_only_used_frames(tmp_path):
    # a velocity smoother: the forward speed creeps up 1 mm/s per second, then a turn
    bag = write_bag(
        tmp_path / "rec",
        seconds=24,
        cmd=lambda t: (40.0 + t, 40.0 + t) if t < 12 else (-20.0, 20.0),
    )
    strict = read_bag_pairs(bag, "/cam", "/cmd_vel")
    loose = read_bag_pairs(bag, "/cam", "/cmd_vel", cmd_tolerance_mm_s=6.0)
    assert np.sum(strict.commands[:, 0] > 0) == 0  # every 0.2 s message starts anew
    forward = loose.commands[:, 0] > 0
    assert forward.sum() == 3  # 2-4, 4-6 s in the first 6 mm/s, 8-10 s in the next
    # the command of a pattern is its interval's mean: about 40 + the interval's mid time
    t = loose.frame_times_s
    mid = 0.5 * (t[loose.src] + t[loose.dst])[forward]
    np.testing.assert_allclose(loose.commands[forward, 0], 40.0 + mid, atol=0.3)
    for p in (strict, loose):
        used = np.unique(np.concatenate([p.src, p.dst]))
        assert used.tolist() == list(range(p.images.shape[0]))


@pytest.mark.parametrize("kind", ["odom", "joints"])
def test_executed_speeds_from_odometry_and_joint_states(tmp_path, kind):
    bag = write_bag(tmp_path / "rec", executed=kind)
    topic = {"odom": "/odom", "joints": "/joint_states"}[kind]
    pairs = read_bag_pairs(bag, "/cam", "/cmd_vel", executed_topic=topic)
    offset = 3.0 if kind == "odom" else 0.0  # the odometry reads 3 mm/s more per wheel
    np.testing.assert_allclose(pairs.executed, pairs.commands + offset, atol=1e-3)
    by_ex = read_bag_pairs(bag, "/cam", "/cmd_vel", executed_topic=topic, segment_by="executed")
    np.testing.assert_allclose(by_ex.commands, by_ex.executed, atol=1e-3)
    assert by_ex.commands[0].tolist() == pytest.approx([50 + offset] * 2, abs=1e-3)


def test_joint_names_are_checked(tmp_path):
    bag = write_bag(tmp_path / "rec", executed="joints")
    with pytest.raises(ImportBagError, match=r"joints \['wheel_l'\] not in the JointState"):
        read_bag_pairs(
            bag, "/cam", "/cmd_vel", executed_topic="/joint_states", left_joints=["wheel_l"]
        )


# ------------------------------------------------------------------------------ clocks


def test_image_stamps_on_another_clock_are_detected(tmp_path):
    bag = write_bag(tmp_path / "rec", header_offset_s=3.0)
    ds, caught = imported(tmp_path, bag)
    assert any("disagree with the receive times" in c and "+3.000 s" in c for c in caught)
    assert ds.metadata["clock"]["clock"] == "receive times"
    # receive times give the true labels: 2-4, 4-6 s forward, 8-10, 10-12 s turning
    assert ds.commands.tolist() == [[50, 50]] * 2 + [[-30, 30]] * 2
    with pytest.raises(ImportBagError, match=r"another clock .* --stamps receive"):
        read_bag_pairs(bag, "/cam", "/cmd_vel", stamps="header")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pairs = read_bag_pairs(bag, "/cam", "/cmd_vel", stamps="receive")
    assert pairs.commands.tolist() == [[50, 50]] * 2 + [[-30, 30]] * 2


# ------------------------------------------------------------------------------ streaming


def _import_peak(bag: Path, out: Path, **kw) -> int:
    """tracemalloc's peak (bytes) over one import (numpy's arrays are traced)."""
    tracemalloc.start()
    try:
        import_bag(bag, "/cam", "/cmd_vel", out, progress=False, **kw)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize("kind", ["retina", "sectors"])
def test_import_streams_the_bag(tmp_path, kind):
    """50 and 200 frames (12 and 46 MB raw): the import's peak does not grow with the bag.

    The sensing is built inside each import from the geometry, as ``import-bag`` does, and is
    in the measurement (about 10 MB at 240 x 320, a one-off cost that depends on the image size);
    a small bag is imported first so that the lazy imports and the type store, also one-off, are
    not. Both lengths must give the same peak to within 2 MB (the output grows by 40 x 40 float32
    per frame: 0.2 MB here), where holding a tenth of the 150 extra raw frames would add 3.5 MB.
    The former importer held every raw image: 69 MB here. Process peak RSS at 480 x 640:
    ``benchmarks/bench_bag_memory.py``.
    """
    h, w = 240, 320
    disc = (165.5, 120.0, 100.0)
    cmd = lambda t: (40.0, 40.0) if (t // 10) % 2 == 0 else (-20.0, 20.0)  # noqa: E731
    geo = CameraGeometry.build(center_px=disc[:2], mirror_radius_px=disc[2])
    bags = {
        n: write_bag(
            tmp_path / f"b{n}", seconds=(n - 1) / 2, cam_hz=2.0, size=(h, w), disc=disc, cmd=cmd
        )
        for n in (50, 200)
    }
    small = write_bag(tmp_path / "small", seconds=6.5, size=(h, w), disc=disc)
    import_bag(
        small, "/cam", "/cmd_vel", tmp_path / "s.h5", geometry=geo, kind=kind, progress=False
    )
    peak = {
        n: _import_peak(bag, tmp_path / f"d{n}.h5", geometry=geo, kind=kind)
        for n, bag in bags.items()
    }
    ds = load_dataset(tmp_path / "d200.h5")
    assert ds.n_patterns == 39 and ds.n_frames == 49  # 10 sequences of 4 (the last: 3) patterns
    raw = {n: n * h * w * 3 for n in bags}
    text = ", ".join(
        f"{n} frames: peak {peak[n] / 1e6:.1f} MB of {raw[n] / 1e6:.0f} MB raw" for n in bags
    )
    assert peak[200] < raw[200] / 3, text  # the former importer: 1.5 x raw
    # 150 more raw frames are 35 MB: holding a tenth of them would show
    assert peak[200] - peak[50] < 2e6, text
