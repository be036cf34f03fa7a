"""Import of ROS 1 and ROS 2 bags that the tests write themselves with ``rosbags``."""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

from anticipation.errors import ImportBagError
from anticipation.explore.dataset import load_dataset
from anticipation.explore.rosbag import W_EFF, import_bag, read_bag_pairs, twist_to_wheels

T0 = 1_700_000_000  # bag start, s
CAM_HZ = 10
# (start s, end s, (v_L, v_R) mm/s): three constant-velocity sequences
SCHEDULE = [(0.0, 10.0, (50.0, 50.0)), (10.0, 20.0, (-30.0, 30.0)), (20.0, 30.0, (20.0, 50.0))]


def _cmd_at(t: float) -> tuple[float, float]:
    for s, e, v in SCHEDULE:
        if s <= t < e:
            return v
    return SCHEDULE[-1][2]


def _frame(i: int) -> np.ndarray:
    """An 8x6 RGB image whose first pixel encodes the frame number ``i``."""
    img = np.zeros((6, 8, 3), np.uint8)
    img[0, 0, 0], img[0, 0, 1] = i % 256, i // 256
    return img


def _write_bag(path: Path, ros: int, compressed: bool = False, wheels: bool = False) -> None:
    ts = get_typestore(Stores.ROS1_NOETIC if ros == 1 else Stores.ROS2_HUMBLE)
    T = ts.types
    ser = ts.serialize_ros1 if ros == 1 else ts.serialize_cdr
    img_type = "sensor_msgs/msg/CompressedImage" if compressed else "sensor_msgs/msg/Image"
    cmd_type = "std_msgs/msg/Float32MultiArray" if wheels else "geometry_msgs/msg/Twist"
    writer = Writer1(path) if ros == 1 else Writer2(path, version=9)
    with writer:
        c_img = writer.add_connection("/cam", img_type, typestore=ts)
        c_cmd = writer.add_connection("/cmd", cmd_type, typestore=ts)
        events = [(i / CAM_HZ, "img", i) for i in range(30 * CAM_HZ + 1)]
        events += [(k * 0.2 + 0.01, "cmd", k) for k in range(150)]
        for t, what, i in sorted(events):
            ns = int(round((T0 + t) * 1e9))
            stamp = T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
            seq = {"seq": i} if ros == 1 else {}
            header = T["std_msgs/msg/Header"](**seq, stamp=stamp, frame_id="cam")
            if what == "img":
                if compressed:
                    data = np.frombuffer(
                        iio.imwrite("<bytes>", _frame(i), extension=".png"), np.uint8
                    )
                    msg = T[img_type](header=header, format="png", data=data)
                else:
                    msg = T[img_type](
                        header=header,
                        height=6,
                        width=8,
                        encoding="rgb8",
                        is_bigendian=0,
                        step=24,
                        data=_frame(i).reshape(-1),
                    )
                writer.write(c_img, ns, ser(msg, img_type))
            else:
                vl, vr = _cmd_at(t)
                if wheels:
                    layout = T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
                    msg = T[cmd_type](layout=layout, data=np.array([vl, vr], np.float32))
                else:
                    v3 = T["geometry_msgs/msg/Vector3"]
                    lin = (vl + vr) / 2000.0
                    ang = (vr - vl) / 1000.0 / W_EFF
                    msg = T[cmd_type](
                        linear=v3(x=lin, y=0.0, z=0.0), angular=v3(x=0.0, y=0.0, z=ang)
                    )
                writer.write(c_cmd, ns, ser(msg, cmd_type))


def _index_sensor(img: np.ndarray) -> np.ndarray:
    """Fake sensing: 10 'sectors' all equal to the encoded frame number."""
    return np.full(10, int(img[0, 0, 0]) + 256 * int(img[0, 0, 1]), np.float32)


def _expected_pairs() -> list[tuple[int, int, tuple[float, float], int, int]]:
    """(src frame no., dst frame no., command, sequence, step) for settle = interval = 2 s."""
    out = []
    for seq, (s, e, v) in enumerate(SCHEDULE):
        # command messages arrive 0.01 s after the schedule switches: sequence starts there
        start = s + 0.01 if seq else 0.01
        t = start + 2.0
        step = 2
        while t + 2.0 <= (e + 0.01 if seq < 2 else 30.0) + 0.1:
            out.append((round(t * CAM_HZ), round((t + 2.0) * CAM_HZ), v, seq, step))
            t += 2.0
            step += 1
    return out


@pytest.mark.parametrize(
    ("ros", "compressed", "wheels"),
    [(1, False, False), (2, False, False), (2, True, True), (1, True, False)],
)
def test_bag_import_gives_expected_pairs(tmp_path, ros, compressed, wheels):
    bag = tmp_path / ("rec.bag" if ros == 1 else "rec")
    _write_bag(bag, ros, compressed, wheels)
    out = import_bag(
        bag,
        "/cam",
        "/cmd",
        tmp_path / "ds.h5",
        kind="sectors",
        sensor=_index_sensor,
        progress=False,
    )
    ds = load_dataset(out, kind="sectors")
    got = [
        (int(ds.frames[s, 0]), int(ds.frames[d, 0]), tuple(float(x) for x in c), int(q), int(k))
        for s, d, c, q, k in zip(ds.src, ds.dst, ds.commands, ds.sequence, ds.step, strict=True)
    ]
    want = _expected_pairs()
    assert [g[:2] for g in got] == [w[:2] for w in want]
    np.testing.assert_allclose([g[2] for g in got], [w[2] for w in want], atol=1e-3)
    assert [g[3:] for g in got] == [w[3:] for w in want]
    assert np.all(np.isnan(ds.frame_pose))
    assert ds.metadata["source"]["executed"] == "copied from commands"
    np.testing.assert_array_equal(ds.executed, ds.commands)
    # the first interval of every sequence is never part of a pattern
    assert ds.step.min() == 2


def test_zero_velocity_patterns_and_executed_topic(tmp_path):
    bag = tmp_path / "rec"
    _write_bag(bag, 2)
    pairs = read_bag_pairs(bag, "/cam", "/cmd", executed_topic="/cmd", add_zero_velocity=True)
    zero = pairs.step == 0
    assert zero.sum() == len(SCHEDULE)
    assert np.all(pairs.src[zero] == pairs.dst[zero])
    assert np.all(pairs.commands[zero] == 0)
    moving = ~zero
    np.testing.assert_allclose(pairs.executed[moving], pairs.commands[moving], atol=1e-3)
    assert pairs.images.shape[1:] == (6, 8, 3)


def test_twist_to_wheels_inverts_the_skid_steer_relation():
    vl, vr = twist_to_wheels(0.035, (0.05 - 0.02) / W_EFF)
    assert vl == pytest.approx(20.0)
    assert vr == pytest.approx(50.0)


def test_bag_errors_name_the_problem(tmp_path):
    bag = tmp_path / "rec"
    _write_bag(bag, 2)
    with pytest.raises(
        ImportBagError, match=r"topic '/nope' not in the bag; it has \['/cam', '/cmd'\]"
    ):
        read_bag_pairs(bag, "/nope", "/cmd")
    with pytest.raises(
        ImportBagError, match=r"topic '/cmd' has type geometry_msgs/msg/Twist; expected"
    ):
        read_bag_pairs(bag, "/cmd", "/cmd")
    with pytest.raises(ImportBagError, match="no such bag"):
        read_bag_pairs(tmp_path / "missing", "/cam", "/cmd")
    with pytest.raises(ImportBagError, match="no pair of frames 20 s apart"):
        read_bag_pairs(bag, "/cam", "/cmd", interval_s=20.0)
    (tmp_path / "junk.bag").write_bytes(b"not a bag")
    with pytest.raises(ImportBagError, match="not a readable ROS 1 or ROS 2 bag"):
        read_bag_pairs(tmp_path / "junk.bag", "/cam", "/cmd")


def test_bag_of_rendered_frames_goes_through_the_same_retina(tmp_path):
    """A bag of simulated camera frames gives exactly the retina images of the simulator."""
    from anticipation.sensing.retina import Retina
    from anticipation.world.omnicam import OmniCamera
    from anticipation.world.pioneer import PioneerWorld
    from anticipation.world.scene import load_shipped

    cam = OmniCamera()
    world = PioneerWorld(load_shipped("p2-circle/circle"), camera=cam, seed=0, speed_noise_mm_s=0)
    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    frames = []
    bag = tmp_path / "sim"
    with Writer2(bag, version=9) as w:
        ci = w.add_connection("/omni/compressed", "sensor_msgs/msg/CompressedImage", typestore=ts)
        cc = w.add_connection("/cmd_vel", "geometry_msgs/msg/Twist", typestore=ts)
        v3 = T["geometry_msgs/msg/Vector3"]
        for k in range(13):  # one frame per second for 12 s; 0-6 s forward, 6-12 s turning
            t = float(k)
            vl, vr = (40.0, 40.0) if t < 6 else (-20.0, 20.0)
            ns = int((T0 + t) * 1e9)
            if k in (0, 6):
                lin, ang = (vl + vr) / 2000.0, (vr - vl) / 1000.0 / W_EFF
                msg = T["geometry_msgs/msg/Twist"](
                    linear=v3(x=lin, y=0.0, z=0.0), angular=v3(x=0.0, y=0.0, z=ang)
                )
                w.write(cc, ns, ts.serialize_cdr(msg, "geometry_msgs/msg/Twist"))
            img = world.observe()
            frames.append(img)
            stamp = T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
            header = T["std_msgs/msg/Header"](stamp=stamp, frame_id="omni")
            data = np.frombuffer(iio.imwrite("<bytes>", img, extension=".png"), np.uint8)
            msg = T["sensor_msgs/msg/CompressedImage"](header=header, format="png", data=data)
            w.write(ci, ns, ts.serialize_cdr(msg, "sensor_msgs/msg/CompressedImage"))
            world.step(vl, vr, 1.0)
    # commands are sent once per sequence here: hold them (no watchdog timeout)
    out = import_bag(
        bag,
        "/omni/compressed",
        "/cmd_vel",
        tmp_path / "d.h5",
        progress=False,
        keep_rgb=True,
        cmd_timeout_s=0,
    )
    ds = load_dataset(out, kind="retina")
    # sequences start at 0 s and 6 s; frames every 2 s after a 2 s settle: 2-4-6, 8-10-12
    assert ds.commands.tolist() == [[40.0, 40.0]] * 2 + [[-20.0, 20.0]] * 2
    assert ds.step.tolist() == [2, 3, 2, 3]
    retina = Retina(cam)
    used = [2, 4, 6, 8, 10, 12]
    np.testing.assert_array_equal(ds.rgb, np.stack([frames[k] for k in used]))
    np.testing.assert_array_equal(ds.frames, np.stack([retina.process(frames[k]) for k in used]))
