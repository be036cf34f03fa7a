"""Movement plans of P1 §4.1–4.2: every avoidance rule on hand-made sector values, the distance
plan's stop on a scripted anticipator, and the closed loop on an ideal flat-world anticipator."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from anticipation.errors import ConfigError
from anticipation.simulate.plans import (
    CONTINUE,
    DEAD_END,
    PASSAGE,
    REACHED,
    AvoidancePlan,
    DistancePlan,
    StopConditions,
    run_rule_plan,
    thresholds_in_metres,
)

INF = math.inf


# --- the avoidance rules, one by one (robot's point of view: left, front, right) --------------
@pytest.mark.parametrize(
    ("sectors", "command", "status"),
    [
        # dead end: front <= 6, or all <= 8
        ((15.0, 6.0, 15.0), (0, 0), DEAD_END),
        ((3.0, 6.0, 3.0), (0, 0), DEAD_END),
        ((8.0, 8.0, 8.0), (0, 0), DEAD_END),
        ((7.5, 7.9, 8.0), (0, 0), DEAD_END),
        # not a dead end: front just above 6 with a side above 8 -> the side rules decide
        ((15.0, 6.01, 15.0), (60, 60), CONTINUE),
        ((8.0, 8.0, 8.01), (50, 20), CONTINUE),  # left 8 < right: gentle right turn
        # sharp turn away from a near obstacle on the right: (-30, 30) (a left turn)
        ((12.0, 15.0, 7.0), (-30, 30), CONTINUE),
        ((INF, 9.0, 2.0), (-30, 30), CONTINUE),
        # ... and on the left: (30, -30)
        ((7.0, 15.0, 12.0), (30, -30), CONTINUE),
        # the gentle band (7, 11]: leftward (20, 50) away from the right, (50, 20) from the left
        ((15.0, 15.0, 7.01), (20, 50), CONTINUE),
        ((15.0, 15.0, 11.0), (20, 50), CONTINUE),
        ((11.0, 15.0, 15.0), (50, 20), CONTINUE),
        ((9.0, 30.0, 30.0), (50, 20), CONTINUE),
        # just outside the gentle band: forward at 60
        ((15.0, 15.0, 11.01), (60, 60), CONTINUE),
        # ties match neither turn ("smaller than" is strict)
        ((7.0, 15.0, 7.0), (60, 60), CONTINUE),
        ((10.0, 15.0, 10.0), (60, 60), CONTINUE),
        # passage: all >= 20 (inf = no obstacle in the sector)
        ((20.0, 20.0, 20.0), (0, 0), PASSAGE),
        ((INF, INF, INF), (0, 0), PASSAGE),
        ((19.99, 20.0, 20.0), (60, 60), CONTINUE),
        # a near side wins over the passage test (it cannot be >= 20 then anyway)
        ((25.0, 25.0, 10.0), (20, 50), CONTINUE),
    ],
)
def test_avoidance_rules(sectors, command, status):
    cmd, stat = AvoidancePlan().decide(np.array([sectors]))
    assert stat[0] == status
    assert tuple(cmd[0]) == command


def test_sharp_turn_wins_over_gentle_band_and_forward():
    plan = AvoidancePlan()
    # 7 px is the sharp-turn limit, not the gentle band
    cmd, _ = plan.decide(np.array([[30.0, 30.0, 7.0], [30.0, 30.0, 7.000001]]))
    assert tuple(cmd[0]) == (-30, 30)
    assert tuple(cmd[1]) == (20, 50)


sector_value = st.one_of(st.floats(0.0, 40.0, allow_nan=False), st.just(INF))


@settings(max_examples=200, deadline=None)
@given(left=sector_value, front=sector_value, right=sector_value)
def test_avoidance_is_mirror_symmetric(left, front, right):
    plan = AvoidancePlan()
    cmd, stat = plan.decide(np.array([[left, front, right], [right, front, left]]))
    assert stat[0] == stat[1]
    assert tuple(cmd[0]) == tuple(cmd[1][::-1])
    # every command is one of the plan's five
    allowed = {(0, 0), (60, 60), (-30, 30), (30, -30), (20, 50), (50, 20)}
    assert tuple(cmd[0]) in allowed


@settings(max_examples=200, deadline=None)
@given(left=sector_value, front=sector_value, right=sector_value)
def test_batched_decision_equals_row_by_row(left, front, right):
    plan = AvoidancePlan()
    rows = np.array([[left, front, right], [front, right, left], [right, left, front]])
    cmd, stat = plan.decide(rows)
    for k in range(3):
        c1, s1 = plan.decide(rows[k : k + 1])
        assert s1[0] == stat[k]
        assert np.array_equal(c1[0], cmd[k])


def test_turns_go_away_from_the_near_side():
    # (vL, vR) with vR > vL turns the robot counter-clockwise (to the left), away from the right
    cmd, _ = AvoidancePlan().decide(np.array([[30.0, 30.0, 5.0], [30.0, 30.0, 10.0]]))
    assert all(c[1] > c[0] for c in cmd)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"sharp_turn_px": 0.0}, "'sharp_turn_px' must be a finite number > 0; got 0.0"),
        ({"gentle_turn_px": 7.0}, "'gentle_turn_px' must exceed 'sharp_turn_px'; got 7.0"),
        ({"max_steps": 0}, "'max_steps' must be an integer >= 1; got 0"),
        ({"gentle_turn_mm_s": (50.0, 20.0)}, "'gentle_turn_mm_s' must be a pair (vL, vR)"),
    ],
)
def test_avoidance_rejects_bad_parameters(kwargs, message):
    with pytest.raises(ConfigError) as info:
        AvoidancePlan(**kwargs)
    assert message in str(info.value)


def test_stop_conditions_reject_overlapping_thresholds():
    with pytest.raises(ConfigError, match="'passage_px' must exceed"):
        StopConditions(passage_px=8.0)


def test_rules_reject_bad_sector_arrays():
    with pytest.raises(ConfigError, match=r"shape \(B, 3\)"):
        AvoidancePlan().decide(np.zeros((2, 4)))
    with pytest.raises(ConfigError, match="NaN"):
        AvoidancePlan().decide(np.array([[1.0, np.nan, 1.0]]))


# --- the distance plan on a scripted anticipator ------------------------------------------------
class ApproachAnticipator:
    """Pixel [0, 0] holds the distance to the obstacle in front; each step at speed v removes
    ``v / 50`` px from it (1 px per step at the paper's 50 mm/s). Records the commands seen."""

    def __init__(self):
        self.calls: list[np.ndarray] = []

    def step(self, images, commands):
        self.calls.append(commands.numpy().copy())
        out = images.clone()
        out[:, 0, 0] -= commands[:, 0] / 50.0
        return out


def front_reader(images):
    d = images[:, 0, 0].astype(np.float64)
    return np.stack([np.full_like(d, INF), d, np.full_like(d, INF)], axis=1)


def start_images(distances):
    img = np.zeros((len(distances), 40, 40), dtype=np.float32)
    img[:, 0, 0] = distances
    return img


def test_distance_plan_stops_at_7px_and_counts_steps():
    fake = ApproachAnticipator()
    res = DistancePlan().run(fake, start_images([12.0, 7.0, 7.5, 20.0]), front_reader, keep=True)
    # 12 -> 7 after 5 steps; 7 is already at the threshold; 7.5 needs one; 20 needs 13
    assert res.steps.tolist() == [5, 0, 1, 13]
    assert res.verdicts == ["reached"] * 4
    assert all(np.all(c == 50.0) for c in fake.calls)
    # finished simulations leave the batch: the first call has the 3 still running
    assert [len(c) for c in fake.calls][:2] == [3, 2]
    assert sum(len(c) for c in fake.calls) == res.steps.sum()
    for k, n in enumerate(res.steps):
        assert res.images[k].shape == (n + 1, 40, 40)
        assert res.sectors[k].shape == (n + 1, 3)
        assert res.commands[k].shape == (n, 2)
        assert res.sectors[k][-1, 1] <= 7.0
        assert np.all(res.sectors[k][:-1, 1] > 7.0)


def test_distance_plan_step_cap_leaves_verdict_undecided():
    res = DistancePlan(max_steps=4).run(ApproachAnticipator(), start_images([30.0]), front_reader)
    assert res.verdicts == [None]
    assert res.steps.tolist() == [4]
    assert not res.decided[0]


@settings(max_examples=30, deadline=None)
@given(d=st.floats(0.0, 40.0), stop=st.floats(1.0, 12.0))
def test_distance_plan_count_is_ceiling_of_gap(d, stop):
    res = DistancePlan(stop_px=stop).run(ApproachAnticipator(), start_images([d]), front_reader)
    expected = max(0, math.ceil(np.float32(d) - np.float32(stop) - 1e-5))
    assert abs(int(res.steps[0]) - expected) <= 1  # float32 rounding at the exact boundary
    assert res.sectors[0][-1, 1] <= stop


@settings(max_examples=30, deadline=None)
@given(distances=st.lists(st.floats(0.0, 30.0), min_size=1, max_size=5))
def test_a_batch_runs_as_its_simulations_alone(distances):
    """The whole-batch steps (no gather, no scatter) and the shrinking batch give each
    simulation exactly what it gets when run alone; the start images are left untouched."""
    start = start_images(distances)
    kept = start.copy()
    res = DistancePlan().run(ApproachAnticipator(), start, front_reader, keep=True)
    np.testing.assert_array_equal(start, kept)
    for k, d in enumerate(distances):
        alone = DistancePlan().run(
            ApproachAnticipator(), start_images([d]), front_reader, keep=True
        )
        assert res.steps[k] == alone.steps[0] and res.verdicts[k] == alone.verdicts[0]
        np.testing.assert_array_equal(res.images[k], alone.images[0])
        np.testing.assert_array_equal(res.sectors[k], alone.sectors[0])


def test_distance_plan_decide_codes():
    cmd, stat = DistancePlan().decide(np.array([[1.0, 7.0, 1.0], [1.0, 7.1, 1.0]]))
    assert stat.tolist() == [REACHED, CONTINUE]
    assert cmd.tolist() == [[50.0, 50.0], [50.0, 50.0]]


def test_run_rule_plan_rejects_a_reader_of_the_wrong_length():
    with pytest.raises(ConfigError, match="returned 1 rows for 2 images"):
        run_rule_plan(
            DistancePlan().decide,
            ApproachAnticipator(),
            start_images([10.0, 11.0]),
            lambda im: np.ones((1, 3)),
            max_steps=3,
        )


def test_thresholds_in_metres():
    table = thresholds_in_metres(AvoidancePlan(), lambda px: px * 0.05)
    assert table["passage_px"] == (20.0, pytest.approx(1.0))
    assert set(table) == {
        "dead_end_front_px",
        "dead_end_all_px",
        "sharp_turn_px",
        "gentle_turn_px",
        "passage_px",
    }
    assert thresholds_in_metres(DistancePlan(), lambda px: 2 * px) == {"stop_px": (7.0, 14.0)}


# --- closed loop on an ideal flat world ---------------------------------------------------
SCALE_PX_PER_M = 20.0
W_EFF = 0.588
CENTRE = 20.0


class FlatWorldAnticipator:
    """Ideal ego-motion of a flat world: obstacle pixels (top view, forward = up, left = left)
    are moved as the robot's arc motion in 2 s dictates and rendered again."""

    def step(self, images, commands):
        out = torch.zeros_like(images)
        for b in range(len(images)):
            rows, cols = np.nonzero(images[b].numpy() > 0.5)
            x = (CENTRE - rows) / SCALE_PX_PER_M  # forward, m
            y = (CENTRE - cols) / SCALE_PX_PER_M  # left, m
            vl, vr = (float(v) / 1000.0 for v in commands[b])
            omega = (vr - vl) / W_EFF
            dt = 2.0
            th = omega * dt
            v = (vl + vr) / 2
            if abs(omega) < 1e-12:
                dx, dy = v * dt, 0.0
            else:
                dx, dy = v / omega * math.sin(th), v / omega * (1 - math.cos(th))
            px, py = x - dx, y - dy
            nx = math.cos(th) * px + math.sin(th) * py
            ny = -math.sin(th) * px + math.cos(th) * py
            r = np.rint(CENTRE - nx * SCALE_PX_PER_M).astype(int)
            c = np.rint(CENTRE - ny * SCALE_PX_PER_M).astype(int)
            ok = (r >= 0) & (r < 40) & (c >= 0) & (c < 40)
            out[b, r[ok], c[ok]] = 1.0
        return out


def flat_sectors(images):
    out = np.full((len(images), 3), INF)
    for b, img in enumerate(images):
        rows, cols = np.nonzero(img > 0.5)
        fx, ly = CENTRE - rows, CENTRE - cols
        bearing = np.degrees(np.arctan2(ly, fx))
        dist = np.hypot(fx, ly)
        for k, (lo, hi) in enumerate(((18, 54), (-18, 18), (-54, -18))):
            inside = (bearing >= lo) & (bearing < hi)
            if inside.any():
                out[b, k] = dist[inside].min()
    return out


def render(points):
    img = np.zeros((40, 40), dtype=np.float32)
    for fx, ly in points:
        img[int(CENTRE - fx), int(CENTRE - ly)] = 1.0
    return img


def wall(x0, y0, x1, y1):
    n = int(max(abs(x1 - x0), abs(y1 - y0))) + 1
    return [(x0 + (x1 - x0) * t / (n - 1), y0 + (y1 - y0) * t / (n - 1)) for t in range(n)]


def test_avoidance_on_flat_world_tells_dead_end_from_passage():
    passage = render(wall(4, 8, 12, 8) + wall(4, -8, 12, -8))
    dead_end = render(wall(2, 8, 14, 8) + wall(2, -8, 14, -8) + wall(14, -8, 14, 8))
    res = AvoidancePlan().run(
        FlatWorldAnticipator(), np.stack([passage, dead_end]), flat_sectors, keep=True
    )
    assert res.verdicts == ["passage", "dead_end"]
    assert 1 <= res.steps[0] <= 20 and 1 <= res.steps[1] <= 20


def test_avoidance_turn_moves_the_near_obstacle_away_from_the_front():
    # a wall close on the robot's right: the plan turns left, and the wall's bearing becomes
    # more negative (further to the right) in the next mental image
    img = render(wall(2, -5, 10, -5))
    s0 = flat_sectors(img[None])
    cmd, _ = AvoidancePlan().decide(s0)
    assert tuple(cmd[0]) == (-30, 30)
    nxt = FlatWorldAnticipator().step(torch.from_numpy(img[None]), torch.from_numpy(cmd)).numpy()
    s1 = flat_sectors(nxt)
    assert s1[0, 2] > s0[0, 2]
