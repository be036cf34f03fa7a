"""act.pass's report: the targets state what they check, the set-ups carry their own names."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from anticipation.experiments.act._drives import setup_name, shipped_setups, tally
from anticipation.experiments.act.passage import PassConfig, result
from anticipation.experiments.p1._judgments import TrainingRun
from anticipation.world.scene import shipped_scene_paths


def test_every_setup_is_named_after_its_scene_file():
    scenes = shipped_setups()
    stems = sorted(p.stem for p in shipped_scene_paths("p1-deadend"))
    assert [setup_name(s) for s in scenes] == stems  # 01-u ... 11-sparse-corridor ... 16-arc-exit


def _measured(failing: set[str], bumped: set[str] = frozenset()):
    scenes = shipped_setups()
    runs = [TrainingRun("F1D1", "f", "d"), TrainingRun("F1D2", "f", "d2")]

    def drive(scene, run):
        bad = run.label == "F1D2" and setup_name(scene) in failing
        hit = run.label == "F1D2" and setup_name(scene) in bumped
        return {
            "label": scene.label,
            "success": not bad and not hit,
            "outcome": "bumped" if hit else ("max_steps" if bad else "stopped"),
            "steps": 4,
            "collisions": int(hit),
            "plan_s_mean": 0.01,
        }

    outs = [{p: [drive(s, r) for s in scenes] for p in ("rules", "open_loop")} for r in runs]
    tallies = {r.label: {p: tally(o[p]) for p in o} for r, o in zip(runs, outs, strict=True)}
    clf = SimpleNamespace(n_examples_=10, n_contacts_=2)
    return {"scenes": scenes, "runs": runs, "outs": outs, "tallies": tallies, "classifier": clf}


def test_the_table_labels_each_setup_by_its_scene_name():
    res = result(PassConfig(), _measured(set()), [])
    rows = res.tables["drives per set-up"]
    assert [r["setup"] for r in rows[:16]] == [setup_name(s) for s in shipped_setups()]
    assert {r["setup"] for r in rows if r["label"] == "passage"} >= {
        "11-sparse-corridor",
        "12-sparse-corridor",
        "15-arc-exit",
        "16-arc-exit",
    }


@pytest.mark.parametrize(
    ("failing", "bumped", "met"),
    [
        (set(), set(), [True, True]),
        ({"15-arc-exit"}, set(), [False, True]),  # 7 of 8 passages in one run: missed
        ({"13-horseshoe"}, set(), [True, False]),  # 7 of 8 dead ends in one run: missed
        (set(), {"01-u"}, [False, False]),  # one collision in any rules drive misses both
    ],
)
def test_the_targets_say_all_8_in_every_run_and_check_just_that(failing, bumped, met):
    res = result(PassConfig(), _measured(failing, bumped), [])
    passages, dead_ends = res.targets
    assert "every training run (2): all 8 passages driven through" in passages.description
    assert "all 8 dead ends recognised and stopped in front" in dead_ends.description
    for t in res.targets:
        assert "0 collisions in any rules drive" in t.description
        assert "issue 16: >= 15 of 16" in t.description
    assert [passages.meets, dead_ends.meets] == met
