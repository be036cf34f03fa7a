"""``p2.validation``: Table 1's protocol on validation circles, per configuration (no targets)."""

import json
import math

import pytest

from anticipation.experiments import all_experiments, experiment_modules
from anticipation.experiments.base import RunContext
from anticipation.experiments.p2 import validation as V
from anticipation.experiments.p2._goal_runs import METHODS
from anticipation.experiments.p2._table1_rows import ROWS

ROW_KEYS = ("exact", "within_one", "closer", "right_direction", "mse_per_link", "mean_links")


@pytest.fixture(scope="module")
def res(tmp_path_factory):
    ctx = RunContext(out_dir=tmp_path_factory.mktemp("p2val"), scale="tiny", seed=3)
    return all_experiments()[V.ID].run(ctx)


def test_it_is_registered_beside_the_other_experiments():
    exps = all_experiments()
    assert "p2.validation" in experiment_modules() and exps[V.ID].paper == "p2"
    # the ids stay as before, plus this one
    assert {"p1.validation", "p2.fig4", "p2.table1", "p2.fig13", "p3.fig4"} <= set(exps)


def test_rows_for_each_configuration_and_method_and_no_targets(res):
    out = res.to_json()
    json.dumps(out, allow_nan=False)
    assert res.id == V.ID and not res.targets and not res.paper and "tiny" in res.notes
    confs = res.values["configurations"]
    assert set(confs) == set(V.CONFIGURATIONS) == {"measured", "plain"}
    assert confs["measured"]["cem_speed_noise_mm_s"] > 0.0
    assert confs["plain"]["cem_speed_noise_mm_s"] == 0.0
    n = V.ValidationConfig.for_scale("tiny")
    for c in V.CONFIGURATIONS:
        assert set(confs[c]["rows"]) == set(METHODS)
        for m in METHODS:
            rows = confs[c]["rows"][m]
            assert rows["n_runs"] == n.circles * n.goal_sequences * n.goal_runs
            for key in ROW_KEYS[:4]:
                assert 0.0 <= rows[key] <= 100.0
            assert rows["exact"] <= rows["within_one"]
            assert rows["mse_per_link"] >= 0.0
    # the noise reaches only CEM: SA's and Powell's runs are the same in both configurations
    for m in ("anneal", "powell"):
        assert confs["measured"]["rows"][m] == confs["plain"]["rows"][m]
    table = res.tables["validation rows"]
    assert [r["row"] for r in table] == [label for key, label, _ in ROWS if key in ROW_KEYS]
    assert {"CEM (measured)", "CEM (plain)", "measured − plain"} <= set(table[0])
    assert len(res.tables["validation circles"]) == n.circles
    d = res.values["decision"]
    assert set(d["per_row"]) == set(ROW_KEYS) and d["default"] == "measured"
    assert d["supports"] in (None, "measured", "plain")


def test_decide_counts_rows_and_clearness():
    base = dict.fromkeys(ROW_KEYS, 50.0) | {"mse_per_link": 1.0, "mean_links": 2.0}
    se = dict.fromkeys(ROW_KEYS, 1.0)
    better = base | {"exact": 60.0, "within_one": 52.0, "mse_per_link": 0.5}
    d = V.decide({"measured": better, "plain": base}, {"measured": se, "plain": se})
    assert d["rows_won"] == {"measured": 3, "plain": 0}
    assert d["supports"] == "measured" and d["clearly"] and d["agrees_with_default"]
    worse = base | {"closer": 40.0}
    d = V.decide({"measured": worse, "plain": base}, {"measured": se, "plain": se})
    assert d["supports"] == "plain" and d["clearly"] and not d["agrees_with_default"]
    tie = V.decide({"measured": base, "plain": base}, {"measured": se, "plain": se})
    assert tie["supports"] is None and not tie["clearly"] and tie["agrees_with_default"]
    # better on more rows, but one row clearly worse: not clear
    mixed = better | {"closer": 40.0}
    d = V.decide({"measured": mixed, "plain": base}, {"measured": se, "plain": se})
    assert d["supports"] == "measured" and not d["clearly"]


def test_sizes_stay_cheap_and_use_validation_seeds():
    from anticipation.world.validation import validation_goal_seeds

    quick = V.ValidationConfig.for_scale("quick")
    assert quick.circles * quick.goal_sequences * quick.goal_runs <= 12
    assert quick.validation_seed == 7301
    paper = V.ValidationConfig.for_scale("paper")
    assert paper.circles * paper.goal_sequences * paper.goal_runs >= 400
    assert all(math.log2(s) >= 40 for s in validation_goal_seeds(quick.validation_seed))
