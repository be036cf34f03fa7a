"""The prediction horizons of act.pass: the rules', the learned policy's, the open loop's."""

from __future__ import annotations

from types import SimpleNamespace

from hypothesis import given
from hypothesis import strategies as st

from anticipation.experiments.act import _drives
from anticipation.experiments.act._drives import (
    LEARNED_HORIZON,
    RULES_HORIZON,
    drive_setups,
    plan_horizon,
)
from anticipation.experiments.act.passage import PassConfig


@given(max_steps=st.integers(1, 1000), k=st.integers(1, 1000))
def test_a_replanning_policy_uses_its_own_horizon_and_the_open_loop_covers_the_drive(max_steps, k):
    assert plan_horizon("rules", k, max_steps) == RULES_HORIZON
    assert plan_horizon("learned", k, max_steps) == LEARNED_HORIZON
    for policy in ("rules", "learned"):
        whole = plan_horizon(policy, None, max_steps)
        assert whole >= max_steps  # one plan for every command of the drive
        assert whole >= plan_horizon(policy, k, max_steps)


def test_act_pass_drives_with_the_validated_horizons():
    for scale in ("quick", "paper"):
        cfg = PassConfig.for_scale(scale)
        assert (cfg.horizon, cfg.learned_horizon) == (RULES_HORIZON, LEARNED_HORIZON)
        assert cfg.max_steps > cfg.horizon  # so the open loop's plan is longer than a cycle's


def test_drive_setups_gives_each_policy_its_horizon(monkeypatch):
    import anticipation.act.episodes as episodes
    import anticipation.act.planners as planners

    made = []

    class Recorder:
        def __init__(self, anticipator, plan, reader, horizon):
            self.plan, self.horizon = plan, horizon
            made.append(self)

    driven = []

    def fake_episode(scene, planner, replan_every, max_steps, seed):
        driven.append((type(planner.plan).__name__, planner.horizon, replan_every))
        return {"label": "passage", "success": True, "collisions": 0}, None, None

    monkeypatch.setattr(planners, "AvoidancePlanner", Recorder)
    monkeypatch.setattr(episodes, "pass_episode", fake_episode)
    monkeypatch.setattr(_drives.J, "load_run", lambda run: None)
    clf = SimpleNamespace(predict_risk=None)
    job = {
        "run": None,
        "scenes": ["a"],
        "seeds": [0],
        "classifier": clf,
        "threshold": 0.5,
        "horizon": 12,
        "learned_horizon": 40,
        "max_steps": 60,
        "replan_every": 3,
        "policies": ("rules", "open_loop", "learned"),
    }
    out = drive_setups(job)
    assert set(out) == {"rules", "open_loop", "learned"}
    assert driven == [
        ("AvoidancePlan", 12, 3),
        ("AvoidancePlan", 60, None),  # the open loop's one plan covers the whole drive
        ("LearnedAvoidancePlan", 40, 3),
    ]
