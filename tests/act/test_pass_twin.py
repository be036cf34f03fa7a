"""act.pass's transport-model twin (``act.pass.transport``): registered, run, selected, cached."""

from __future__ import annotations

from pathlib import Path

from anticipation.experiments.base import ExperimentResult, RunContext


def _registry():
    from anticipation.experiments.driver.reproduce import discover

    experiments, errors = discover()
    assert errors == []
    return experiments


def test_act_pass_has_a_transport_twin_listed_right_after_it():
    from anticipation.experiments.act import passage
    from anticipation.experiments.driver.reproduce import select_experiments
    from anticipation.experiments.p1.variants import forward_of

    reg = _registry()
    twin = reg["act.pass.transport"]
    assert twin.paper == "p1" and twin.title == f"{passage.EXPERIMENT.title} [transport model]"
    assert twin.run.args[:2] == (passage.run, "transport")
    assert forward_of(twin.id) == "transport" and forward_of("act.pass") == "p1"
    ids = [e.id for e in select_experiments(reg, None)]
    assert ids[ids.index("act.pass") + 1] == "act.pass.transport"
    assert "act.goal.transport" not in reg  # act.goal simulates P2's sector model, no twin


def test_the_twin_runs_with_the_transport_model_and_prefixes_its_figures(tmp_path):
    from anticipation.experiments.act.variants import run_twin

    seen = {}

    def base_run(ctx):
        seen["model"] = ctx.forward_model
        seen["figure"] = ctx.figure_path("act_pass_drive.gif")[1]
        return ExperimentResult("act.pass", "act.pass: driving")

    ctx = RunContext(tmp_path, scale="tiny")
    res = run_twin(base_run, "transport", "act.pass.transport", ctx)
    assert seen == {"model": "transport", "figure": "figures/transport-act_pass_drive.gif"}
    assert res.id == "act.pass.transport" and res.title == "act.pass: driving [transport model]"
    assert ctx.forward_model == "p1"


def test_reproduce_forward_p1_leaves_the_twin_out():
    from anticipation.cli.reproduce import _only_for_forward_models

    only = _only_for_forward_models(None, "p1")
    assert "act.pass" in only and "act.goal" in only and "act.pass.transport" not in only
    only = _only_for_forward_models(None, "transport")
    assert "act.pass.transport" in only and "act.pass" not in only
    assert _only_for_forward_models(["act.pass.transport"], "transport") == ["act.pass.transport"]


def test_the_twins_code_fingerprint_covers_act_pass(monkeypatch):
    from anticipation.experiments.driver.fingerprint import code_fingerprint

    twin = _registry()["act.pass.transport"]
    before = code_fingerprint(twin.run)
    original = Path.read_bytes

    def edited(self):
        data = original(self)
        return data + b"# edited" if self.parts[-2:] == ("act", "passage.py") else data

    monkeypatch.setattr(Path, "read_bytes", edited)
    assert code_fingerprint(twin.run) != before
