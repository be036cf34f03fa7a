"""The tactile exploration among brick arrangements and the learned plan's choice rule."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from anticipation.act import tactile
from anticipation.act.learned import CANDIDATES, LearnedAvoidancePlan
from anticipation.errors import ConfigError
from anticipation.explore.rules import p1_velocity_set
from anticipation.simulate.plans import CONTINUE, DEAD_END
from anticipation.world.validation import tactile_arenas, validation_deadends


@pytest.fixture(scope="module")
def arenas():
    return tactile_arenas(per_kind=1)


def test_tactile_arenas_are_labelled_families_apart_from_the_validation_set_ups(arenas):
    assert len(arenas) == 8 and all(s.name.startswith("tactile-deadend-") for s in arenas)
    assert {s.label for s in arenas} == {"dead_end", "passage"}
    validation = {tuple(s.bricks) for s in validation_deadends(per_kind=1)}
    assert not any(tuple(s.bricks) in validation for s in arenas)
    assert [s.bricks for s in tactile_arenas(per_kind=1)] == [s.bricks for s in arenas]


def _explore(arenas, seed, **kw):
    kw = {"episodes": 2, "max_commands": 5, **kw}
    return tactile.explore_arrangements(arenas[:2], np.random.default_rng(seed), **kw)


def test_explore_records_views_commands_and_bumps_and_ends_an_episode_at_a_bump(arenas):
    recs = _explore(arenas, 0)
    allowed = {tuple(v) for v in np.vstack([CANDIDATES, p1_velocity_set()])}
    assert len(recs) == 4
    for rec in recs:
        s = len(rec["commands"])
        assert 1 <= s <= 5 and rec["images"].shape == (s + 1, 40, 40)
        assert rec["bumped"].shape == (s,) and not rec["bumped"][:-1].any()
        assert {tuple(map(float, c)) for c in rec["commands"]} <= allowed
        assert 0.0 <= rec["images"].min() and rec["images"].max() <= 1.0


def test_explore_is_reproducible_from_its_generator(arenas):
    a, b = _explore(arenas, 3), _explore(arenas, 3)
    for ra, rb in zip(a, b, strict=True):
        for key in ("images", "commands", "bumped"):
            np.testing.assert_array_equal(ra[key], rb[key])


def test_repertoire_share_one_draws_only_the_repertoire(arenas):
    only = np.array([[60.0, 60.0]])
    recs = _explore(arenas, 1, repertoire=only, repertoire_share=1.0)
    assert all((rec["commands"] == 60.0).all() for rec in recs)


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"episodes": 0}, "episodes"),
        ({"max_commands": 1.5}, "max_commands"),
        ({"max_hold": 0}, "max_hold"),
        ({"repertoire_share": 1.2}, "repertoire_share"),
    ],
)
def test_explore_refuses_bad_sizes_naming_the_field(arenas, kw, field):
    with pytest.raises(ConfigError, match=field):
        tactile.explore_arrangements(arenas[:1], np.random.default_rng(0), **kw)


def _recording(commands, bumped):
    s = len(commands)
    images = np.arange(s + 1, dtype=np.float32)[:, None, None] * np.ones((1, 40, 40), np.float32)
    return {
        "images": images / (s + 1),
        "commands": np.asarray(commands, np.float32),
        "bumped": np.asarray(bumped, bool),
    }


def test_recordings_examples_join_episodes_and_skip_still_ones():
    fwd = [60.0, 60.0]
    recs = [
        _recording([fwd] * 3, [0, 0, 1]),
        _recording([[0.0, 0.0]], [0]),
        _recording([fwd] * 4, [0] * 4),
    ]
    x, c, y = tactile.recordings_examples(recs)
    # the bumped episode: view 0 free (3 commands before the bump), views 1, 2 hit; the still
    # episode skipped; the 4-command free one: views 0-2 free, view 3 dropped (ran out)
    assert y.tolist() == [0, 1, 1, 0, 0, 0] and x.shape == (6, 40, 40) and c.shape == (6, 2)
    short = _recording([fwd], [0])  # one free command: too short to tell, nothing labelled
    assert len(tactile.recordings_examples([*recs, short])[2]) == 6
    with pytest.raises(ConfigError, match="no recording has a moving command"):
        tactile.recordings_examples([_recording([[0.0, 0.0]], [0]), short])
    bad = {**short, "bumped": np.zeros(3, bool)}
    with pytest.raises(ConfigError, match=r"recording 0 has images \(2, 40, 40\)"):
        tactile.recordings_examples([bad])


def test_examples_round_trip_and_bad_files_name_what_they_lack(tmp_path):
    x = np.random.default_rng(0).random((4, 40, 40)).astype(np.float32)
    c, y = np.tile(CANDIDATES[1], (4, 1)), np.array([0, 1, 0, 1], np.float32)
    path = tactile.save_examples(tmp_path / "ex.npz", x, c, y)
    for got, want in zip(tactile.load_examples(path), (x, c, y), strict=True):
        np.testing.assert_array_equal(got, want)
    np.savez(tmp_path / "other.npz", images=x, commands=c)
    with pytest.raises(
        ConfigError, match=r"other\.npz: not labelled tactile examples: it lacks labels"
    ):
        tactile.load_examples(tmp_path / "other.npz")
    np.savez(tmp_path / "short.npz", images=x, commands=c, labels=y[:3])
    with pytest.raises(ConfigError, match=r"short\.npz: .*mismatched shapes"):
        tactile.load_examples(tmp_path / "short.npz")
    with pytest.raises(ConfigError, match="cannot read it"):
        tactile.load_examples(tmp_path / "missing.npz")


def test_fit_classifier_reads_labelled_examples(tmp_path):
    from anticipation.experiments.act._drives import fit_classifier

    rng = np.random.default_rng(0)
    x = rng.random((60, 40, 40)).astype(np.float32)
    c = CANDIDATES[rng.integers(0, 3, 60)]
    y = (x[:, :20].mean((1, 2)) > 0.5).astype(np.float32)
    clf = fit_classifier(str(tactile.save_examples(tmp_path / "ex.npz", x, c, y)), epochs=3)
    assert clf.n_examples_ == 60 and clf.n_contacts_ == int(y.sum())


risk = st.floats(0.0, 1.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(risk, risk, risk), min_size=1, max_size=8),
    st.floats(0.05, 0.95),
    st.floats(0.0, 0.3),
)
def test_learned_choice_is_safe_and_stops_only_when_nothing_is(rows, threshold, bias):
    r = np.array(rows)
    plan = LearnedAvoidancePlan(None, threshold=threshold, forward_bias=bias)
    cmds, status = plan.decide(r)
    for k, (left, fwd, right) in enumerate(r):
        if min(left, fwd, right) >= threshold:
            assert status[k] == DEAD_END and (cmds[k] == 0).all()
            continue
        assert status[k] == CONTINUE
        chosen = int(np.flatnonzero((CANDIDATES == cmds[k]).all(axis=1))[0])
        assert r[k, chosen] < threshold  # never a command it deems unsafe
        if fwd < threshold and fwd - bias <= min(left, right):
            assert chosen == 1  # straight on unless a turn is safer by more than the bias
        if chosen != 1:
            assert r[k, chosen] == min(left, right)


@settings(max_examples=25, deadline=None)
@given(pool=st.integers(1, 7), n=st.integers(1, 9), seed=st.integers(0, 2**16))
def test_the_classifiers_numpy_path_is_its_torch_network(pool, n, seed):
    """The CPU's NumPy prediction (used by the plans) against the torch network it copies,
    for pool sizes that divide 40 and ones that leave a remainder (avg_pool2d drops it)."""
    import torch

    from anticipation.act.learned import ContactClassifier

    rng = np.random.default_rng(seed)
    x = rng.random((40, 40, 40), dtype=np.float32)
    c = CANDIDATES[rng.integers(0, 3, 40)]
    y = (x[:, :20].mean((1, 2)) > 0.5).astype(np.float32)
    y[:2] = [0, 1]
    clf = ContactClassifier(epochs=3, pool=pool, seed=seed).fit(x, c, y)
    with torch.no_grad():
        for p in clf.net_.parameters():  # weights large enough that the tanh saturates too
            p.mul_(float(rng.uniform(1, 30)))
    images, commands = x[:n], c[:n]
    fast = clf.predict_proba(images, torch.from_numpy(commands))
    with torch.no_grad():
        ref = torch.sigmoid(clf.net_(clf._features(images, commands, clf.device))[:, 0]).numpy()
    assert fast.shape == (n,) and fast.dtype == np.float32
    np.testing.assert_allclose(fast, ref, atol=2e-6, rtol=1e-5)
    # the plan's reading: every image with each candidate, the image's share computed once
    risks = clf.candidate_risks(images, CANDIDATES)
    pairs = clf.predict_proba(np.repeat(images, 3, axis=0), np.tile(CANDIDATES, (n, 1)))
    assert risks.shape == (n, 3)
    np.testing.assert_allclose(risks, pairs.reshape(n, 3), atol=2e-6, rtol=1e-5)
    plan = LearnedAvoidancePlan(clf)
    np.testing.assert_allclose(plan.reader(images), risks, atol=0, rtol=0)
