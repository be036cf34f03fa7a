"""Tests of the papers' items added by issue 14: P1 Fig. 14 and ⟨m⟩, P2 Figs. 4 and 12."""

import json

import numpy as np
import pytest

from anticipation.experiments import all_experiments

IDS = ("p1.fig14", "p1.units", "p2.fig4", "p2.fig12")


@pytest.fixture(scope="module")
def ctx(tmp_path_factory):
    from anticipation.experiments.base import RunContext

    return RunContext(
        out_dir=tmp_path_factory.mktemp("missing"), scale="tiny", seed=0, progress=False
    )


@pytest.fixture(scope="module")
def results(ctx):
    """Each experiment run once at tiny scale (they share the cache of one RunContext)."""
    exps = all_experiments()
    return {i: exps[i].run(ctx) for i in IDS}


def _check_common(ctx, res, n_targets):
    out = res.to_json()
    json.dumps(out, allow_nan=False)
    assert len(out["targets"]) == n_targets
    assert all(isinstance(t["meets_target"], bool) for t in out["targets"])
    for fig in res.figures:
        assert (ctx.out_dir / fig.path).is_file()


def test_registered_by_discovery():
    assert set(IDS) <= set(all_experiments())


# ----------------------------------------------------------------------------- P1 Fig. 14
# (the emerged-blob count itself: tests/sensing/test_obstacles.py)
def test_fig14_experiment(ctx, results):
    from anticipation.experiments.p1 import fig14 as p1_fig14

    res = results["p1.fig14"]
    _check_common(ctx, res, 1)
    v = res.values
    cfg = p1_fig14.Fig14Config.for_scale("tiny")
    qs = list(cfg.qs)
    assert v["q"] == qs and v["steps"] == cfg.steps
    for key in ("emerged", "emerged_near", "spurious"):
        assert len(v["per_step"][key]["mean"]) == len(qs)
        assert all(x >= 0 for x in v["per_step"][key]["mean"])
    # the near ones are a subset of all emerged ones
    near, emerged = v["per_step"]["emerged_near"]["mean"], v["per_step"]["emerged"]["mean"]
    assert all(n <= e for n, e in zip(near, emerged, strict=True))
    assert len(res.figures) == 2
    rates = res.targets[0].measured["per step"]
    top = max(qs)
    expected = all(rates[f"q={top}"] > rates[f"q={q}"] for q in qs if 1 <= q <= 5)
    assert res.targets[0].meets == expected


# ----------------------------------------------------------------------------- P1 ⟨m⟩
def test_units_experiment(ctx, results):
    from anticipation.denoise.patches import PatchDenoiser
    from anticipation.experiments.p1 import _pipeline as pipe
    from anticipation.experiments.p1.denoiser_units import units_of

    res = results["p1.units"]
    _check_common(ctx, res, 1)
    v = res.values
    den = PatchDenoiser.load(pipe.p1_denoiser(ctx, run=0, q=5))
    u = units_of(den)
    assert len(u["units"]) == 100
    assert sum(u["units"]) == sum(mx.n_units for mx in den.mixtures_ if mx is not None)
    assert v["per_run"][0]["mean_units"] == pytest.approx(np.mean(u["units"]))
    # every fitted tile follows m = N // 100 + 1 (capped by N) for the tiny data
    n = np.asarray(den.n_train_)
    np.testing.assert_array_equal(u["units"], np.minimum(np.where(n > 0, n // 100 + 1, 0), n))
    assert v["denoise_complexity"] == pytest.approx(100 * v["mean_units"] * 5 * 64)
    assert v["forward_complexity"] == v["n_P"] * v["n_H"] * v["n_I"]
    assert (v["n_H"], v["n_I"]) == (15, 123)
    assert res.targets[0].meets == (0.1 <= v["complexity_ratio"] <= 10.0)


# ----------------------------------------------------------------------------- P2 Fig. 4
def test_fig4_velocity_counts_on_hand_made_commands():
    from anticipation.experiments.p2.fig4 import shape_of, velocity_counts

    counts = velocity_counts([(20, 40)] * 3 + [(-60, 60)])
    assert counts[4, 5] == 3 and counts[0, 6] == 1 and counts.sum() == 4
    with pytest.raises(ValueError, match="off the 20 mm/s grid"):
        velocity_counts([(10, 20)])
    even = np.full((7, 7), 5)
    even[3, 3] = 0
    s = shape_of(even)
    assert s["cv"] == 0 and s["pairs_present"] == 48 and s["straight_over_others"] == 1.0
    even[np.arange(7), np.arange(7)] = 10
    even[3, 3] = 0
    assert shape_of(even)["straight_over_others"] == pytest.approx(2.0)


def test_fig4_experiment(ctx, results):
    res = results["p2.fig4"]
    _check_common(ctx, res, 2)
    v = res.values
    assert np.asarray(v["counts"]).sum() == v["intervals"]
    assert v["images"] > v["intervals"] / 5  # at most five intervals per series
    assert res.targets[0].meets == (v["pairs_present"] == 48 and v["zero_pair_count"] == 0)


# ----------------------------------------------------------------------------- P2 Fig. 12
def test_fig12_experiment(ctx, results):
    res = results["p2.fig12"]
    _check_common(ctx, res, 2)
    for name, sector in (("A", 4), ("B", 0)):
        e = res.values[name]
        assert e["sector"] == sector and e["n_links"] >= 1
        assert len(e["observed_px"]) == len(e["predicted_px"]) == e["n_links"] + 1
        assert e["observed_px"][0] == pytest.approx(e["predicted_px"][0])  # the start image
        assert e["final_px"] == pytest.approx(e["observed_px"][-1])
        assert np.all(np.abs(np.asarray(e["commands"])) <= 60.0 + 1e-9)
        bearing = np.degrees(np.arctan2(e["left_m"], e["forward_m"]))
        assert e["bearing_deg"] == pytest.approx(bearing)
