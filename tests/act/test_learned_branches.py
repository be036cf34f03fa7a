"""The learned policy's turn branches (``LearnedAvoidancePlan.branch_hold``) on a scripted world.

The mental image carries a lateral position x (pixel [0, 0]) and a depth (pixel [0, 1]); the
gentle left turn moves x by -1, the right turn by +1, every step adds 1 to the depth. A wall
fills the depths from ``wall`` on for every x >= ``opening`` + 1: only far enough left is
there a way through. The reader gives each candidate risk 1 when its next position lies in the
wall, else 0 (the learned classifier replaced by the truth).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from anticipation.act.learned import CANDIDATES, LearnedAvoidancePlan
from anticipation.errors import ConfigError

HORIZON = 12


class LateralWorld:
    """Anticipator of the scripted world: x += (v_L - v_R) / 30, depth += 1."""

    def step(self, images, commands):
        out = images.clone()
        out[:, 0, 0] += (commands[:, 0] - commands[:, 1]) / 30.0
        out[:, 0, 1] += 1.0
        return out


def wall_reader(wall: float, opening: float):
    def read(images):
        x, depth = images[:, 0, 0, None], images[:, 0, 1, None]
        dx = (CANDIDATES[None, :, 0] - CANDIDATES[None, :, 1]) / 30.0
        blocked = (depth + 1 >= wall) & (x + dx >= opening + 1)
        return blocked.astype(np.float64)

    return read


def starts(xs):
    img = np.zeros((len(xs), 40, 40), np.float32)
    img[:, 0, 0] = xs
    return img


def plan_of(hold: int) -> LearnedAvoidancePlan:
    return LearnedAvoidancePlan(
        None, threshold=0.5, forward_bias=0.1, max_steps=HORIZON, branch_hold=hold
    )


def test_a_held_turn_finds_the_way_the_greedy_plan_misses():
    reader = wall_reader(wall=3, opening=-3)
    greedy = plan_of(0).run(LateralWorld(), starts([0.0]), reader)
    assert greedy.verdicts == ["dead_end"] and greedy.steps.tolist() == [2]
    res = plan_of(6).run(LateralWorld(), starts([0.0]), reader, keep=True)
    assert res.verdicts == [None]  # clear to the horizon: the drive goes on
    cmds = res.commands[0]
    assert cmds.shape == (HORIZON, 2)
    assert (cmds[:6] == CANDIDATES[0]).all()  # the left turn held
    assert (cmds[6:] == CANDIDATES[1]).all()  # then greedy: straight on, beside the wall
    # every branch's prediction steps count: greedy 2, left 12, right 2 (into the wall)
    assert res.steps.tolist() == [2 + HORIZON + 2]
    assert res.images[0].shape == (HORIZON + 1, 40, 40) and res.sectors[0].shape == (13, 3)


def test_nothing_clear_is_a_dead_end_and_a_clear_greedy_plan_is_kept_as_it_is():
    closed = wall_reader(wall=3, opening=-100)  # no way through at all
    res = plan_of(6).run(LateralWorld(), starts([0.0]), closed)
    assert res.verdicts == ["dead_end"]
    free = wall_reader(wall=3, opening=-3)
    alone = plan_of(0).run(LateralWorld(), starts([-9.0]), free, keep=True)
    both = plan_of(6).run(LateralWorld(), starts([-9.0]), free, keep=True)
    assert alone.verdicts == both.verdicts == [None]
    np.testing.assert_array_equal(alone.commands[0], both.commands[0])
    np.testing.assert_array_equal(alone.images[0], both.images[0])
    assert both.steps.tolist() == [3 * HORIZON]


def test_of_two_clear_turns_the_one_whose_riskiest_step_is_safer():
    def reader(images):  # straight on walks into a wall; left stays at 0.3, right at 0.1
        x, depth = images[:, 0, 0], images[:, 0, 1]
        risk = np.where((x < 0)[:, None], 0.3, 0.1) * np.ones((1, 3))
        risk[x == 0] = 1.0
        risk[depth == 0] = [0.4, 0.0, 0.4]
        return risk

    greedy = plan_of(0).run(LateralWorld(), starts([0.0]), reader)
    assert greedy.verdicts == ["dead_end"] and greedy.commands[0][0].tolist() == [60, 60]
    res = plan_of(3).run(LateralWorld(), starts([0.0]), reader)
    assert res.verdicts == [None]
    assert res.commands[0][0].tolist() == CANDIDATES[2].tolist()  # right: 0.1 against 0.3


@settings(max_examples=40, deadline=None)
@given(
    xs=st.lists(st.integers(-6, 3), min_size=1, max_size=4),
    wall=st.integers(1, 8),
    opening=st.integers(-8, 2),
    hold=st.integers(1, 8),
)
def test_branches_only_add_ways_through(xs, wall, opening, hold):
    """A start the greedy plan finds clear keeps the greedy result; the branches turn a greedy
    dead end into a way through only, never the other way; a batch decides each start alone."""
    reader = wall_reader(wall, opening)
    img = starts([float(x) for x in xs])
    greedy = plan_of(0).run(LateralWorld(), img, reader)
    res = plan_of(hold).run(LateralWorld(), img, reader)
    for k, x in enumerate(xs):
        if greedy.verdicts[k] != "dead_end":
            assert res.verdicts[k] == greedy.verdicts[k]
            np.testing.assert_array_equal(res.commands[k], greedy.commands[k])
        alone = plan_of(hold).run(LateralWorld(), starts([float(x)]), reader)
        assert alone.verdicts[0] == res.verdicts[k]
        assert alone.steps[0] == res.steps[k]
        np.testing.assert_array_equal(alone.commands[0], res.commands[k])


def test_torch_start_images_are_accepted():
    res = plan_of(6).run(LateralWorld(), torch.from_numpy(starts([0.0])), wall_reader(3, -3))
    assert res.verdicts == [None]


@pytest.mark.parametrize("hold", [-1, 1.5, True, "6"])
def test_branch_hold_must_be_a_non_negative_integer(hold):
    with pytest.raises(ConfigError, match="branch_hold"):
        LearnedAvoidancePlan(None, branch_hold=hold)


def test_a_clear_greedy_plan_wins_over_a_safer_turn():
    def reader(images):  # straight on stays at 0.3 (safe), right at 0.1
        x, depth = images[:, 0, 0], images[:, 0, 1]
        risk = np.where((x > 0)[:, None], 0.1, 0.3) * np.ones((1, 3))
        risk[depth == 0] = [0.4, 0.0, 0.4]
        return risk

    greedy = plan_of(0).run(LateralWorld(), starts([0.0]), reader)
    res = plan_of(3).run(LateralWorld(), starts([0.0]), reader)
    assert greedy.verdicts == res.verdicts == [None]
    np.testing.assert_array_equal(res.commands[0], greedy.commands[0])
    assert (res.commands[0] == CANDIDATES[1]).all()
