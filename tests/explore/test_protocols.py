"""Exploration protocols: velocity sets, P1's too-close rule, P2's rules, seeds, interruption."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from anticipation.errors import ConfigError, ExperimentError
from anticipation.explore import _protocol_base as B
from anticipation.explore import p1_protocol as P1
from anticipation.explore.dataset import load_dataset
from anticipation.explore.protocols import (
    PROTOCOLS,
    Clearance,
    P1Exploration,
    P2TestExploration,
    P2TrainExploration,
    PioneerFactory,
    collect,
    movement_class,
    p1_velocity_set,
    p2_velocity_set,
    retina_clearance,
    sector_nearest,
)
from anticipation.sensing.retina import Retina
from anticipation.sensing.sectors import SectorSensor
from anticipation.world.omnicam import OmniCamera
from anticipation.world.robot import MoveResult


@pytest.fixture(scope="module")
def camera():
    return OmniCamera()


@pytest.fixture(scope="module")
def retina(camera):
    return Retina(camera)


class LoggingFactory(PioneerFactory):
    """Real PioneerWorlds whose step/observe calls are logged (commands and poses)."""

    def __init__(self, camera, deviate_every=0, deviation=15.0):
        super().__init__(camera, 6.0)
        self.log = []
        self.deviate_every = deviate_every
        self.deviation = deviation

    def __call__(self, scene, seed):
        world = super().__call__(scene, seed)
        log, every, dev = self.log, self.deviate_every, self.deviation
        step, n = world.step, [0]

        def logged_step(vl, vr, dt=2.0):
            before = world.pose
            res = step(vl, vr, dt)
            n[0] += 1
            if every and n[0] % every == 0 and not res.contact:
                ex = (res.executed[0] + dev, res.executed[1])
                res = MoveResult(res.pose, ex, False, None, None)
            log.append(("step", (float(vl), float(vr)), before, res.pose, dt, res))
            return res

        world.step = logged_step
        return world


# ------------------------------------------------------------------ velocity sets
def test_p1_velocity_set_and_its_exclusion_rule():
    v = p1_velocity_set()
    assert v.shape == (38, 2)
    pairs = {tuple(map(int, p)) for p in v}
    assert len(pairs) == 38 and (0, 0) not in pairs
    full = {(20 * i, 20 * j) for i in range(-3, 4) for j in range(-3, 4)} - {(0, 0)}
    excluded = full - pairs
    # exactly the fast turns: opposite signs with one wheel at +-60 mm/s
    assert excluded == {(a, b) for a, b in full if a * b < 0 and max(abs(a), abs(b)) == 60}
    assert len(excluded) == 10
    assert (60, -40) in excluded and (-20, 60) in excluded and (40, -40) in pairs


def test_p2_velocity_set_and_movement_classes():
    v = p2_velocity_set()
    assert v.shape == (48, 2)
    assert not np.any(np.all(v == 0, axis=1))
    assert set(np.unique(v)) == {-60.0, -40.0, -20.0, 0.0, 20.0, 40.0, 60.0}
    cls = movement_class(v)
    assert (cls == 1).sum() == 15 and (cls == -1).sum() == 15 and (cls == 0).sum() == 18
    assert movement_class(np.array([0.0, 20.0])) == 1
    assert movement_class(np.array([-20.0, 0.0])) == -1
    assert movement_class(np.array([20.0, -40.0])) == 0


# ------------------------------------------------------------------ P1 too-close rule
def _blob(retina, bearing_deg, dist_px):
    """A retina image with one 2x2 obstacle at ``dist_px`` from the robot centre."""
    img = np.zeros((40, 40), np.float32)
    row, col = retina.robot_center
    b = math.radians(bearing_deg)
    r, c = row - dist_px * math.cos(b), col + dist_px * math.sin(b)  # up = ahead, right = left
    img[int(round(r)) - 1 : int(round(r)) + 1, int(round(c)) - 1 : int(round(c)) + 1] = 1.0
    return img


def test_retina_clearance_directions(retina):
    c = retina_clearance(_blob(retina, 0, 8), retina.robot_center)
    assert 6 < c.front < 9 and math.isinf(c.rear) and math.isinf(c.side)
    c = retina_clearance(_blob(retina, 90, 8), retina.robot_center)
    assert 6 < c.left < 9 and math.isinf(c.right) and math.isinf(c.front)
    c = retina_clearance(_blob(retina, -90, 8), retina.robot_center)
    assert 6 < c.right < 9 and math.isinf(c.left)
    c = retina_clearance(_blob(retina, 180, 14), retina.robot_center)
    assert 12 < c.rear < 15 and math.isinf(c.front)
    assert math.isinf(retina_clearance(np.zeros((40, 40)), retina.robot_center).nearest)


def test_p1_blocks_only_moves_toward_close_obstacles(retina):
    p = P1Exploration()
    v = p1_velocity_set()
    total, spin = v.sum(1), movement_class(v) == 0
    close_ahead = retina_clearance(_blob(retina, 0, 5.5), retina.robot_center)
    b = p.blocked(close_ahead, v)
    assert np.all(b[total > 0]) and not np.any(b[(total < 0) & ~spin])
    assert np.all(b[spin])  # 5.5 px ahead: the corners would sweep into it
    far_ahead = retina_clearance(_blob(retina, 0, 9), retina.robot_center)
    assert not p.blocked(far_ahead, v).any()
    behind = retina_clearance(_blob(retina, 180, 13), retina.robot_center)
    b = p.blocked(behind, v)
    assert np.all(b[total < 0]) and not np.any(b[total > 0])
    left = retina_clearance(_blob(retina, 90, 7.5), retina.robot_center)
    b = p.blocked(left, v)
    assert np.all(b[spin]) and np.all(b[v[:, 1] > v[:, 0]])
    assert not np.any(b[(v[:, 1] <= v[:, 0]) & ~spin])  # turning away or straight is fine


@pytest.fixture(scope="module")
def p1_run(camera):
    fac = LoggingFactory(camera)
    p = P1Exploration(scenes=("p1-train/train-2",), patterns=60, camera=camera)
    return p, p.run(3, progress=False, world_factory=fac), fac.log


def test_p1_no_pattern_from_a_first_interval(p1_run):
    p, ds, log = p1_run
    steps = [e for e in log if e[0] == "step"]
    after = {}  # pose after a step -> (index, command)
    for i, e in enumerate(steps):
        after[e[3]] = (i, e[1])
    moving = ~ds.is_zero_velocity
    assert moving.sum() > 0
    from anticipation.world.scene import Pose

    poses = [Pose(*map(float, fp)) for fp in ds.frame_pose]
    for i in np.flatnonzero(moving):
        i_src, cmd_src = after[poses[ds.src[i]]]
        i_dst, cmd_dst = after[poses[ds.dst[i]]]
        cmd = tuple(map(float, ds.commands[i]))
        # the start image was taken after an interval already driven with the same command,
        # and the pattern is the very next interval
        assert cmd_src == cmd and cmd_dst == cmd and i_dst == i_src + 1
        assert ds.step[i] >= 2
    # every stored image comes at the end of an interval of its sequence, none at its start
    for fp in poses:
        assert fp in after


def test_p1_zero_velocity_patterns_present(p1_run):
    _, ds, _ = p1_run
    zero = ds.is_zero_velocity
    assert zero.any()
    assert np.all(ds.step[zero] == 0) and np.all(ds.commands[zero] == 0)
    # one per sequence that got an image, and it is that sequence's first image
    for s in np.unique(ds.sequence):
        rows = np.flatnonzero(ds.sequence == s)
        z = rows[zero[rows]]
        assert z.size == 1
        moving = rows[~zero[rows]]
        if moving.size:
            first = moving[np.argmin(ds.step[moving])]
            assert ds.src[first] == ds.src[z[0]] and ds.step[first] == 2
    share = ds.metadata["stats"]["zero_velocity_share"]
    assert share == pytest.approx(zero.mean())


def test_p1_early_end_rule_follows_the_retina(p1_run, retina):
    p, ds, _ = p1_run
    v = ds.commands
    contacts = {(c["sequence"], c["step"]) for c in ds.metadata["contacts"]}
    ended_early = 0
    for s in np.unique(ds.sequence):
        rows = np.flatnonzero((ds.sequence == s) & ~ds.is_zero_velocity)
        for i in rows:  # no interval was driven from an image that blocks its command
            c = retina_clearance(ds.frames[ds.src[i]], retina.robot_center)
            assert not p.blocked(c, v[i][None].astype(float))[0]
        if rows.size and rows.size < p.max_intervals - 1:
            last = rows[np.argmax(ds.step[rows])]
            if (s, int(ds.step[last]) + 1) in contacts:
                continue
            if ds.n_patterns - 1 == last:
                continue  # the collection target was reached
            c = retina_clearance(ds.frames[ds.dst[last]], retina.robot_center)
            assert p.blocked(c, v[last][None].astype(float))[0]
            ended_early += 1
    assert ended_early > 0


def test_p1_early_end_triggers_in_front_of_a_wall(camera):
    """Driving at a wall, sequences end on images within P1's thresholds, before contact."""
    from anticipation.world.scene import Brick, Pose, Scene

    wall = tuple(Brick(0.88, y, math.pi / 2) for y in (-0.36, -0.12, 0.12, 0.36))
    scene = Scene("wall", Pose(0.0, 0.0, 0.0), wall)

    class Forward(PioneerFactory):
        def __call__(self, sc, seed):
            w = super().__call__(sc, seed)
            w.reset = lambda pose=None: Pose(0.0, 0.0, 0.0)
            return w

    p = P1Exploration(scenes=(scene,), patterns=3, camera=camera, start_margin_m=0.0)
    orig = P1.p1_velocity_set
    try:  # only forward at 60 mm/s: 0.12 m per interval toward a wall 0.51 m ahead
        P1.p1_velocity_set = lambda: np.array([[60.0, 60.0]])
        ds = p.run(0, progress=False, world_factory=Forward(camera, 0.0))
    finally:
        P1.p1_velocity_set = orig
    ret = Retina(camera)
    early = 0
    for s in np.unique(ds.sequence[ds.commands[:, 0] == 60.0]):
        rows = np.flatnonzero((ds.sequence == s) & ~ds.is_zero_velocity)
        fronts = [retina_clearance(ds.frames[ds.src[i]], ret.robot_center).front for i in rows]
        assert all(f > p.front_px for f in fronts)  # it drove on only while not too close
        end = retina_clearance(ds.frames[ds.dst[rows[-1]]], ret.robot_center).front
        if rows.size < p.max_intervals - 1:
            assert end <= p.front_px  # it stopped at an image within P1's thresholds
            assert end >= 5.0  # ... at most slightly inside them, before touching
            early += 1
    assert early == 1 and ds.n_patterns == 3  # zero + 2 moves: images 0.39, 0.27, 0.15 m
    assert ds.metadata["stats"]["contacts"] == 0


def test_no_progress_is_an_error(camera):
    from anticipation.world.scene import Brick, Pose, Scene

    wall = tuple(Brick(0.38, y, math.pi / 2) for y in (-0.36, -0.12, 0.12, 0.36))
    scene = Scene("stuck", Pose(0.0, 0.0, 0.0), wall)

    class Stuck(PioneerFactory):
        def __call__(self, sc, seed):
            w = super().__call__(sc, seed)
            w.reset = lambda pose=None: Pose(0.0, 0.0, 0.0)
            return w

    p = P1Exploration(scenes=(scene,), patterns=5, camera=camera, start_margin_m=0.0)
    orig = P1.p1_velocity_set
    try:
        P1.p1_velocity_set = lambda: np.array([[60.0, 60.0]])
        with pytest.raises(
            ExperimentError, match=r"'stuck': 50 intervals in 50 sequences gave 0 of 5 patterns"
        ):
            p.run(0, progress=False, world_factory=Stuck(camera, 0.0))
    finally:
        P1.p1_velocity_set = orig


def test_zero_share_cap(camera):
    p = P1Exploration(scenes=("p1-train/train-2",), patterns=40, camera=camera, max_zero_share=0.1)
    ds = p.run(3, progress=False)
    assert ds.n_patterns == 40
    assert ds.is_zero_velocity.mean() <= 0.1 + 1e-9


# ------------------------------------------------------------------ P2 rules
def test_sector_nearest_and_p2_near_obstacle_rules():
    bearings = SectorSensor.sector_bearings_deg()
    free = np.full(10, 80.0)
    p = P2TrainExploration()
    v = p2_velocity_set()
    assert p.allowed(free, bearings, v).all()
    ahead = free.copy()
    ahead[1] = 45.0  # front-right, -36 deg
    u, b = sector_nearest(ahead, bearings, 50.0, 48.5)
    assert u == pytest.approx(0.9) and b == pytest.approx(-36.0)
    near, astern = p.near_px, p.near_astern_px
    assert near < astern < 50.0  # P2's camera: the back keeps a greater distance (P2 §2.3)
    ahead[1] = near - 1.0
    assert np.array_equal(p.allowed(ahead, bearings, v), movement_class(v) == -1)
    behind = free.copy()
    behind[5] = astern - 0.5  # straight back: the astern threshold applies
    assert near < behind[5]
    assert np.array_equal(p.allowed(behind, bearings, v), movement_class(v) == 1)
    behind[5] = astern + 0.5
    assert p.allowed(behind, bearings, v).all()
    side_back = free.copy()
    side_back[3] = near - 1.0  # -108 deg: behind the robot's middle
    assert np.array_equal(p.allowed(side_back, bearings, v), movement_class(v) == 1)


def test_p2_test_reflexes_and_change_limit():
    bearings = SectorSensor.sector_bearings_deg()
    p = P2TestExploration()
    v = p2_velocity_set()
    free = np.full(10, 80.0)
    right = free.copy()
    right[2] = 40.0  # -72 deg
    left = free.copy()
    left[8] = 40.0  # +72 deg
    assert p.reflex(free, bearings) is None
    assert p.reflex(right, bearings) == "right" and p.reflex(left, bearings) == "left"
    front, back = free.copy(), free.copy()
    front[0], back[5] = 30.0, 30.0
    assert p.reflex(front, bearings) == "front" and p.reflex(back, bearings) == "back"
    zero = np.zeros(2)
    r = v[p.choices("right", zero, v)]
    assert len(r) and np.all((r[:, 0] > 0) & (r[:, 1] < 0) & (np.abs(r[:, 0]) > np.abs(r[:, 1])))
    lft = v[p.choices("left", zero, v)]
    assert np.all((lft[:, 1] > 0) & (lft[:, 0] < 0) & (np.abs(lft[:, 1]) > np.abs(lft[:, 0])))
    assert np.all(movement_class(v[p.choices("front", zero, v)]) == -1)
    prev = np.array([60.0, 60.0])
    free_choice = v[p.choices(None, prev, v)]
    assert np.all(np.abs(free_choice - prev) < 80.0)
    # from (60, 60) no backward pair is within the change limit: the most backward one is taken
    fb = v[p.choices("front", prev, v)]
    assert np.all(np.abs(fb - prev) < 80.0) and np.all(fb.sum(1) == 0.0 + fb.sum(1).min())


def test_p2_train_discard_rule_and_series(camera):
    fac = LoggingFactory(camera, deviate_every=4, deviation=15.0)
    p = P2TrainExploration(patterns=40, camera=camera)
    ds = p.run(5, progress=False, world_factory=fac)
    assert ds.n_patterns == 40
    bad = [
        e
        for e in fac.log
        if e[0] == "step" and e[4] == 2.0 and abs(e[5].executed[0] - e[1][0]) > 10.0
    ]
    assert bad, "the fake should have produced deviating intervals"
    assert np.all(np.abs(ds.executed - ds.commands) <= 10.0)
    assert ds.metadata["stats"]["discarded"] >= len(bad)
    # a discarded interval ends its series: nothing of that series follows it
    for e in bad:
        after = np.flatnonzero(np.all(ds.frame_pose == np.array([e[3].x, e[3].y, e[3].heading]), 1))
        assert after.size == 0
    assert ds.step.min() == 1 and ds.step.max() <= p.max_images - 1
    # each series starts with the 1 s acceleration phase; patterns are whole 2 s intervals
    after = {(e[3].x, e[3].y, e[3].heading): (e[1], e[4]) for e in fac.log if e[0] == "step"}
    for i in range(ds.n_patterns):
        cmd = tuple(map(float, ds.commands[i]))
        assert after[tuple(ds.frame_pose[ds.src[i]])][0] == cmd
        assert after[tuple(ds.frame_pose[ds.dst[i]])] == (cmd, 2.0)
        if ds.step[i] == 1:
            assert after[tuple(ds.frame_pose[ds.src[i]])][1] == p.acceleration_s


def test_p2_test_series_structure_and_discard(camera):
    p = P2TestExploration(series=3, camera=camera)
    ds = p.run(2, progress=False)
    assert ds.n_patterns == 3 * 7 and ds.n_frames == 3 * 7 + 3
    for s in np.unique(ds.sequence):
        rows = np.flatnonzero(ds.sequence == s)
        assert ds.step[rows].tolist() == list(range(2, 9))
        cmds = ds.commands[rows]
        assert np.all(np.abs(np.diff(cmds, axis=0)) < 80.0)
        assert np.array_equal(ds.dst[rows[:-1]], ds.src[rows[1:]])
    fac = LoggingFactory(camera, deviate_every=5, deviation=12.0)
    ds2 = p.run(2, progress=False, world_factory=fac)
    assert ds2.metadata["stats"]["discarded"] >= 1
    assert ds2.n_patterns == 3 * 7


# ------------------------------------------------------------------ seeds, files, errors
def test_same_seed_same_dataset_and_workers_do_not_matter(camera, tmp_path):
    p = P2TestExploration(series=2, chunk_series=1, camera=camera)
    a = p.run(11, progress=False)
    b = p.run(11, progress=False, workers=2)
    c = p.run(12, progress=False)
    assert a.content_hash == b.content_hash
    assert a.content_hash != c.content_hash
    p1 = P1Exploration(scenes=("p1-train/train-1",), patterns=12, camera=camera)
    assert p1.run(4, progress=False).content_hash == p1.run(4, progress=False).content_hash


def test_interrupted_collection_leaves_no_half_written_file_and_resumes(
    camera, tmp_path, monkeypatch
):
    p = P2TestExploration(series=3, chunk_series=1, camera=camera)
    out = tmp_path / "test.h5"
    calls = {"n": 0}
    real = P2TestExploration._run_chunk

    def flaky(self, *a, **k):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real(self, *a, **k)

    monkeypatch.setattr(P2TestExploration, "_run_chunk", flaky)
    with pytest.raises(KeyboardInterrupt):
        p.collect(out, 7, progress=False)
    assert not out.exists()
    partial = tmp_path / "test.h5.partial"
    assert sorted(x.name for x in partial.iterdir()) == ["chunk-0000.npz", "run.json"]
    assert not [x for x in tmp_path.iterdir() if x.name.endswith(".tmp")]
    p.collect(out, 7, progress=False)  # resumes: chunk 0 from the checkpoint
    assert calls["n"] == 4 and out.exists() and not partial.exists()
    monkeypatch.setattr(P2TestExploration, "_run_chunk", real)
    fresh = p.run(7, progress=False)
    assert load_dataset(out).content_hash == fresh.content_hash


def test_collect_writes_metadata(tmp_path):
    out = collect("p2-test", "tiny", 0, tmp_path / "t.h5", progress=False, series=2)
    ds = load_dataset(out, kind="sectors")
    m = ds.metadata
    assert m["protocol"] == "p2-test" and m["seed"] == 0 and m["params"]["scale"] == "tiny"
    assert m["scenes"] == ["p2-circle"] and m["paper_section"] == "P2 §2.3"
    # P2's camera (world.omnicam.p2_camera), not P1's default
    assert m["camera"]["focal_px"] == 210.0 and m["camera"]["height_m"] == 0.7
    assert "threshold" in m["sensor"]
    assert set(PROTOCOLS) == {"p1", "p2-train", "p2-test"}


def test_scale_sizes_and_parameter_errors():
    assert P1Exploration.for_scale("paper").patterns == 9443
    assert P2TrainExploration.for_scale("paper").patterns == 5466
    assert P2TestExploration.for_scale("paper").series == 138
    assert P1Exploration.for_scale("tiny").patterns <= 300
    assert 4000 <= P1Exploration.for_scale("quick").patterns <= 6000
    with pytest.raises(
        ConfigError, match=r"scale 'huge'; allowed: one of \('tiny', 'quick', 'paper'\)"
    ):
        P1Exploration.for_scale("huge")
    with pytest.raises(
        ConfigError,
        match=r"P1Exploration: parameter 'front_px' = -1; allowed: a number in \[0, 10000\]",
    ):
        P1Exploration(front_px=-1)
    with pytest.raises(
        ConfigError, match=r"parameter 'max_zero_share' = 1.0; allowed: a number in \[0, 0.999\]"
    ):
        P1Exploration(max_zero_share=1.0)
    with pytest.raises(ConfigError, match=r"unknown protocol 'p9'; allowed: p1, p2-train, p2-test"):
        collect("p9", "tiny", 0, "x.h5")
    with pytest.raises(ConfigError, match=r"seed -1; allowed: an int >= 0"):
        P2TestExploration(series=1).run(-1, progress=False)
    assert dataclasses.is_dataclass(P1Exploration)
    assert isinstance(Clearance(1, 2, 3, 1, 0.0).front, int)


def test_wedged_robot_is_put_down_again():
    from anticipation.world.robot import brick_clearance
    from anticipation.world.scene import load_shipped

    class Fake:
        scene = load_shipped("p2-circle/circle")
        poses = []

        def reset(self, pose):
            self.poses.append(pose)

    rec, world, rng = B._Chunk(), Fake(), np.random.default_rng(0)
    rec.stuck = B.RESCUE_AFTER - 1
    assert not B._maybe_rescue(rec, world, rng, 0.15) and not world.poses
    rec.stuck += 1
    assert B._maybe_rescue(rec, world, rng, 0.15)
    assert rec.rescues == 1 and rec.stuck == 0
    assert brick_clearance(Fake.scene, world.poses[0]) >= 0.15
