"""The recursive search of P1 §4.3 on a scripted anticipator: branching order, depth limit,
stop conditions, step counts, and level order == depth-first order."""

from __future__ import annotations

import zlib

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from anticipation.errors import ConfigError
from anticipation.simulate.search import RecursiveSearch

LEFT, RIGHT = (20.0, 50.0), (50.0, 20.0)
CODES = {LEFT: 1.0, RIGHT: 2.0}
OPEN, DEAD, FREE = (15.0, 15.0, 15.0), (5.0, 5.0, 5.0), (25.0, 25.0, 25.0)


class TapeAnticipator:
    """The mental image records its own history: pixel [0, 0] = steps so far, [0, 1 + k] = the
    k-th command (1 = left (20, 50), 2 = right (50, 20)); [1, 0] = the start image's id.
    Every call is logged so that the order of the search can be checked."""

    def __init__(self):
        self.log: list[list[tuple[float, float]]] = []

    def step(self, images, commands):
        self.log.append([tuple(float(v) for v in c) for c in commands])
        out = images.clone()
        for b in range(len(out)):
            n = int(out[b, 0, 0])
            out[b, 0, 1 + n] = CODES[tuple(float(v) for v in commands[b])]
            out[b, 0, 0] = n + 1
        return out


def tape(image) -> tuple[str, ...]:
    n = int(image[0, 0])
    return tuple("L" if image[0, 1 + k] == 1.0 else "R" for k in range(n))


def scripted(script: dict, default=OPEN):
    """Sector reader: the command history (as 'L'/'R' per step) -> sector values."""

    def read(images):
        return np.array([script.get(tape(img), default) for img in images], dtype=np.float64)

    return read


def start(n=1):
    img = np.zeros((n, 40, 40), dtype=np.float32)
    img[:, 1, 0] = np.arange(n)
    return img


def flat(log):
    return [c for call in log for c in call]


def test_depth_first_order_alternates_the_first_direction():
    fake = TapeAnticipator()
    res = RecursiveSearch(max_depth=2, order="depth_first").run(fake, start(), scripted({}))
    # root: left first; depth 1: right first; each branch is two steps of its command
    expected = (
        [LEFT, LEFT, RIGHT, RIGHT]  # L, then LR
        + [LEFT, LEFT]  # LL
        + [RIGHT, RIGHT, RIGHT, RIGHT]  # R, then RR (right first at depth 1)
        + [LEFT, LEFT]  # RL
    )
    assert flat(fake.log) == expected
    assert res.verdicts == ["dead_end"]
    assert res.steps.tolist() == [12]  # 6 branches x 2 steps
    assert res.nodes.tolist() == [6]


def test_first_direction_right_mirrors_the_order():
    search = RecursiveSearch(first="right")
    assert [search.command(d, 0) for d in range(4)] == [RIGHT, LEFT, RIGHT, LEFT]
    assert [search.command(d, 1) for d in range(4)] == [LEFT, RIGHT, LEFT, RIGHT]


def test_the_first_path_tried_is_a_zigzag_and_stops_at_a_passage():
    # a passage two steps into the zig-zag L, R, L: found after 3 branches, 6 steps
    script = {("L", "L", "R", "R", "L", "L"): FREE}
    for order in ("depth_first", "level"):
        fake = TapeAnticipator()
        res = RecursiveSearch(max_depth=5, order=order).run(fake, start(), scripted(script))
        assert res.verdicts == ["passage"]
        assert res.steps.tolist() == [6]
        assert res.paths == [(0, 0, 0)]
        assert res.commands[0].tolist() == [list(LEFT)] * 2 + [list(RIGHT)] * 2 + [list(LEFT)] * 2
        # level order computes levels 1-3 whole (2 + 4 + 8 branches) and then stops: nothing
        # deeper precedes the passage found
        assert res.computed_steps.tolist() == [6 if order == "depth_first" else 28]
    # the literal search computes exactly those 6 steps
    fake = TapeAnticipator()
    RecursiveSearch(max_depth=5, order="depth_first").run(fake, start(), scripted(script))
    assert len(flat(fake.log)) == 6


def test_a_dead_end_in_the_first_step_of_a_branch_cuts_it_after_one_step():
    # L dies after one step, R dies after one step: 2 steps, nothing else explored
    script = {("L",): DEAD, ("R",): DEAD}
    for order in ("depth_first", "level"):
        res = RecursiveSearch(max_depth=10, order=order).run(
            TapeAnticipator(), start(), scripted(script)
        )
        assert res.verdicts == ["dead_end"]
        assert res.steps.tolist() == [2]
        assert res.nodes.tolist() == [2]


def test_a_passage_in_the_middle_of_a_branch_ends_the_search():
    script = {("R",): FREE, ("L",): DEAD}
    res = RecursiveSearch(max_depth=3).run(TapeAnticipator(), start(), scripted(script))
    assert res.verdicts == ["passage"]
    assert res.steps.tolist() == [2]  # L: 1 step (dead), R: 1 step (passage)
    assert res.commands[0].tolist() == [list(RIGHT)]


def test_depth_limit():
    # the only passage lies at depth 3 along R, R, R
    script = {("R",) * 6: FREE}
    for depth, verdict in ((2, "dead_end"), (3, "passage")):
        for order in ("depth_first", "level"):
            res = RecursiveSearch(max_depth=depth, order=order).run(
                TapeAnticipator(), start(), scripted(script)
            )
            assert res.verdicts == [verdict]
    full_2 = 2 * (2 + 4)
    res = RecursiveSearch(max_depth=2).run(TapeAnticipator(), start(), scripted(script))
    assert res.steps.tolist() == [full_2]


def test_the_start_image_is_judged_first():
    res = RecursiveSearch().run(TapeAnticipator(), start(), scripted({(): DEAD}))
    assert res.verdicts == ["dead_end"] and res.steps.tolist() == [0]
    res = RecursiveSearch().run(TapeAnticipator(), start(), scripted({(): FREE}))
    assert res.verdicts == ["passage"] and res.steps.tolist() == [0] and res.paths == [()]
    res = RecursiveSearch(max_depth=0).run(TapeAnticipator(), start(), scripted({}))
    assert res.verdicts == ["dead_end"] and res.steps.tolist() == [0]


def test_level_order_batches_every_setup_in_one_call():
    fake = TapeAnticipator()
    RecursiveSearch(max_depth=3).run(fake, start(4), scripted({}))
    # per level: steps_per_branch calls, each with all open nodes of all 4 setups
    assert [len(c) for c in fake.log] == [8, 8, 16, 16, 32, 32]


def random_reader(seed: int, p_dead: float, p_free: float):
    """Each (start image, history) gets a fixed pseudo-random status."""

    def read(images):
        out = []
        for img in images:
            key = f"{seed}|{int(img[1, 0])}|{''.join(tape(img))}".encode()
            u = zlib.crc32(key) / 2**32
            out.append(DEAD if u < p_dead else FREE if u < p_dead + p_free else OPEN)
        return np.array(out, dtype=np.float64)

    return read


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    p_dead=st.floats(0.0, 0.5),
    p_free=st.floats(0.0, 0.15),
    depth=st.integers(0, 5),
    first=st.sampled_from(["left", "right"]),
    steps=st.integers(1, 3),
)
def test_level_order_equals_depth_first(seed, p_dead, p_free, depth, first, steps):
    reader = random_reader(seed, p_dead, p_free)
    kw = {"max_depth": depth, "first": first, "steps_per_branch": steps}
    dfs_fake = TapeAnticipator()
    dfs = RecursiveSearch(order="depth_first", **kw).run(dfs_fake, start(3), reader)
    lvl = RecursiveSearch(order="level", batch_size=5, **kw).run(
        TapeAnticipator(), start(3), reader
    )
    assert lvl.verdicts == dfs.verdicts
    assert lvl.steps.tolist() == dfs.steps.tolist()
    assert lvl.nodes.tolist() == dfs.nodes.tolist()
    assert lvl.paths == dfs.paths
    assert np.all(lvl.computed_steps >= lvl.steps)
    # the literal search computes exactly what it counts
    assert dfs.computed_steps.tolist() == dfs.steps.tolist()
    assert len(flat(dfs_fake.log)) == dfs.steps.sum()
    for k in range(3):
        if dfs.commands[k] is None:
            assert lvl.commands[k] is None
        else:
            assert np.array_equal(lvl.commands[k], dfs.commands[k])


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 10_000), p_dead=st.floats(0.0, 0.4), p_free=st.floats(0.0, 0.1))
def test_sweep_equals_separate_runs(seed, p_dead, p_free):
    reader = random_reader(seed, p_dead, p_free)
    search = RecursiveSearch()
    sweep = search.sweep(TapeAnticipator(), start(3), reader, depths=[0, 1, 3, 4])
    for depth, res in sweep.items():
        alone = RecursiveSearch(max_depth=depth, order="depth_first").run(
            TapeAnticipator(), start(3), reader
        )
        assert res.verdicts == alone.verdicts
        assert res.steps.tolist() == alone.steps.tolist()
        assert res.paths == alone.paths


def test_search_accepts_numpy_returning_anticipators():
    class NumpyTape(TapeAnticipator):
        def step(self, images, commands):
            return super().step(images, commands).numpy()

    res = RecursiveSearch(max_depth=2).run(NumpyTape(), start(2), scripted({}))
    assert res.steps.tolist() == [12, 12]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"max_depth": -1}, "'max_depth' must be an integer >= 0; got -1"),
        ({"steps_per_branch": 0}, "'steps_per_branch' must be an integer >= 1; got 0"),
        ({"first": "up"}, "'first' must be 'left' or 'right'; got 'up'"),
        ({"order": "bfs"}, "'order' must be 'level' or 'depth_first'; got 'bfs'"),
        ({"left_mm_s": (50.0, 20.0)}, "'left_mm_s' must be a pair (vL, vR) with vL < vR"),
    ],
)
def test_search_rejects_bad_parameters(kwargs, message):
    with pytest.raises(ConfigError) as info:
        RecursiveSearch(**kwargs)
    assert message in str(info.value)


def test_sweep_rejects_empty_depths():
    with pytest.raises(ConfigError, match="'depths' must be non-empty"):
        RecursiveSearch().sweep(TapeAnticipator(), start(), scripted({}), depths=[])


def test_search_accepts_torch_start_images():
    res = RecursiveSearch(max_depth=1).run(
        TapeAnticipator(), torch.from_numpy(start(1)), scripted({})
    )
    assert res.steps.tolist() == [4]


def test_replay_reproduces_the_path_and_deepest_is_reported():
    script = {("L", "L", "R", "R", "L", "L"): FREE}
    search = RecursiveSearch(max_depth=5)
    fake = TapeAnticipator()
    res = search.run(fake, start(), scripted(script))
    seq = search.replay(fake, start()[0], res.commands[0])
    assert seq.shape == (7, 40, 40)
    assert tape(seq[-1]) == ("L", "L", "R", "R", "L", "L")
    assert res.deepest == [((0, 0, 0), 2)]
    dead = RecursiveSearch(max_depth=2).run(TapeAnticipator(), start(), scripted({}))
    assert dead.deepest == [((0, 0), 2)]
    np.testing.assert_array_equal(
        search.path_commands((0, 1), last_steps=1), np.array([LEFT, LEFT, LEFT])
    )
