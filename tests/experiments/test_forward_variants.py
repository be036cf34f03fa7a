import pytest

from anticipation.experiments.base import ExperimentResult, RunContext
from anticipation.experiments.p1.variants import (
    WRAPPED,
    forward_of,
    run_with_forward_model,
    variant_id,
)


def test_every_p1_model_experiment_has_a_transport_twin():
    from anticipation.experiments.base import registered

    reg = registered()
    for module in WRAPPED:
        base = module.EXPERIMENT.id
        twin = reg[variant_id(base, "transport")]
        assert twin.paper == "p1" and twin.title.endswith("[transport model]")
        assert forward_of(twin.id) == "transport" and forward_of(base) == "p1"


def test_a_twin_runs_with_its_forward_model_and_prefixes_its_figures(tmp_path):
    seen = {}

    def base_run(ctx):
        seen["model"] = ctx.forward_model
        seen["figure"] = ctx.figure_path("x.png")[1]
        return ExperimentResult("p1.fake", "Fake")

    ctx = RunContext(tmp_path, scale="tiny")
    res = run_with_forward_model(base_run, "transport", "p1.fake.transport", ctx)
    assert seen == {"model": "transport", "figure": "figures/transport-x.png"}
    assert res.id == "p1.fake.transport" and res.title == "Fake [transport model]"
    assert ctx.forward_model == "p1"  # restored for the next experiment


def test_reproduce_forward_option_selects_the_twins():
    from anticipation.cli.reproduce import _only_for_forward_models
    from anticipation.errors import ConfigError

    assert _only_for_forward_models(None, "p1,transport") is None
    only = _only_for_forward_models(["p1"], "p1")
    assert "p1.fig13" in only and not any(i.endswith(".transport") for i in only)
    only = _only_for_forward_models(["p1.fig13", "p1.fig13.transport"], "transport")
    assert only == ["p1.fig13.transport"]
    with pytest.raises(ConfigError, match="allowed models are p1, transport"):
        _only_for_forward_models(None, "mlp")
