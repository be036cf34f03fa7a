"""P2's experiments end to end at tiny scale, and the P2 commands of the CLI."""

import json
import math

import numpy as np
import pytest

from anticipation.cli import main
from anticipation.experiments.base import RunContext, registered
from anticipation.experiments.p2 import _pipeline as P
from anticipation.experiments.p2 import fig13 as p2_fig13

P2_IDS = ("p2.fig9", "p2.fig10", "p2.fig11", "p2.table1", "p2.fig13")


@pytest.fixture(scope="module")
def ctx(tmp_path_factory):
    return RunContext(out_dir=tmp_path_factory.mktemp("p2run"), scale="tiny", seed=3)


@pytest.fixture(scope="module")
def results(ctx):
    import anticipation.experiments.p2.fig9  # noqa: F401
    import anticipation.experiments.p2.fig10  # noqa: F401
    import anticipation.experiments.p2.fig11  # noqa: F401
    import anticipation.experiments.p2.fig13  # noqa: F401
    import anticipation.experiments.p2.table1  # noqa: F401

    reg = registered()
    return {i: reg[i].run(ctx) for i in P2_IDS}


def _finite(x):
    if isinstance(x, dict):
        return all(_finite(v) for v in x.values())
    if isinstance(x, list):
        return all(_finite(v) for v in x)
    return not isinstance(x, float) or math.isfinite(x)


@pytest.mark.parametrize("exp_id", P2_IDS)
def test_experiment_result_is_complete(results, ctx, exp_id):
    res = results[exp_id]
    out = res.to_json()
    json.dumps(out, allow_nan=False)
    assert res.id == exp_id and res.figures and res.notes
    for fig in res.figures:
        assert (ctx.out_dir / fig.path).is_file()
    assert "tiny" in res.notes


def test_fig10_errors_and_appendix_line(results):
    v = results["p2.fig10"].values
    assert len(v["mse_per_sector_px2"]) == len(v["chain_length"]) >= 6
    assert all(e >= 0 for e in v["mse_per_sector_px2"])
    np.testing.assert_allclose(
        v["appendix_prediction_px2"], np.array(v["chain_length"]) * v["one_link_sigma2_px2"]
    )
    assert {t.description[:30] for t in results["p2.fig10"].targets}


def test_fig11_slope_and_share(results):
    v = results["p2.fig11"].values
    assert 0.0 < v["slope"] < 3.0
    assert 0.0 <= v["decreasing_error_share"] <= 1.0


def test_table1_rows(results):
    res = results["p2.table1"]
    rows = res.tables["table1"]
    assert [r["row"] for r in rows][0] == "Found solution (%)"
    for m in ("anneal", "powell", "cem"):
        v = res.values[m]
        assert v["n_runs"] == 2
        for key in ("found", "exact", "within_one", "closer", "right_direction"):
            assert 0.0 <= v[key] <= 100.0
        assert v["exact"] <= v["within_one"]
    assert len(res.targets) == 4


def test_fig13_center_poses(results):
    res = results["p2.fig13"]
    v = res.values
    assert v["n_center_headings"] == 8
    assert len(v["variance_px2"]) == v["n_random_positions"] + 8
    assert all(d < 0.31 for d in v["distance_m"])
    # the random poses' target is computed on the random poses only
    n = v["n_random_positions"]
    rd = np.array(v["distance_m"][:n])
    rc = np.array(v["variance_px2"][:n]) < 1.0
    assert res.targets[0].measured == p2_fig13.random_pose_target(rd, rc).measured
    assert v["center_headings_classified_center"] == res.targets[1].measured["classified"]


def test_fig13_random_pose_target_needs_positives_and_none_beyond_10cm():
    dist = np.array([0.02, 0.08, 0.15, 0.25])
    assert not p2_fig13.random_pose_target(dist, [False] * 4).meets  # nothing classified
    t = p2_fig13.random_pose_target(dist, [True, True, False, False])
    assert t.meets and t.measured["largest distance m"] == 0.08
    t = p2_fig13.random_pose_target(dist, [True, False, True, False])
    assert not t.meets and t.measured["of which beyond 10 cm"] == 1


def test_fig13_reports_p2s_rotation_as_the_simulated_robot_turns_it(results):
    from anticipation.world.robot import W_EFF

    v = results["p2.fig13"].values
    # five 2 s steps at 40 mm/s per wheel: 10 s x 0.08 m/s / W_EFF rad
    expected = math.degrees(10 * 0.080 / W_EFF)
    assert v["rotation_deg_five_steps_world"] == pytest.approx(expected)
    assert results["p2.fig13"].paper["rotation_deg_five_steps_world"] == 72.0


def test_artifacts_are_shared(ctx):
    cache = sorted(p.name for p in ctx.cache_dir.iterdir())
    assert sum(name.startswith("p2-sector-model") for name in cache) == 1
    assert sum(name.startswith("p2-train-data") for name in cache) == 1


def test_cli_train_plan_judge(ctx, tmp_path, capsys):
    data = P.dataset_path(ctx, "p2-train")
    out = tmp_path / "models"
    assert main(["train", "sector", "--data", str(data), "--out", str(out), "--epochs", "50"]) == 0
    assert (out / "manifest.json").is_file()
    from anticipation.world.scene import shipped_scene_paths

    scene = shipped_scene_paths("p2-circle")[0]
    capsys.readouterr()
    args = ["plan", "goal", str(scene), "--sector", "0", "--target", "55", "--models", str(out)]
    assert main([*args, "--method", "powell", "--max-links", "3", "--json"]) == 0
    plan = json.loads(capsys.readouterr().out)
    assert plan["task"] == "plan-goal" and plan["sector"] == 0
    assert len(plan["commands_mm_s"]) == plan["n_links"] <= 3
    assert len(plan["predicted_px"]) == plan["n_links"] + 1
    assert main([*args, "--method", "cem", "--max-links", "2"]) == 0
    text = capsys.readouterr().out
    assert "goal sector 0" in text and "link" in text
    assert main([*args, "--method", "cem", "--speed-noise", "2.6", "--max-links", "2"]) == 0
    assert "goal sector 0" in capsys.readouterr().out
    assert main([*args, "--method", "powell", "--speed-noise", "2.6"]) == 2
    assert "--speed-noise applies to --method cem only" in capsys.readouterr().err
    assert main(["judge", "center", str(scene), "--models", str(out), "--json"]) == 0
    verdict = json.loads(capsys.readouterr().out)
    assert verdict["verdict"] in ("center", "not_center")
    assert len(verdict["frontal_px"]) == 11 and verdict["n_prediction_steps"] == 10


def test_cli_errors(tmp_path, capsys):
    assert main(["judge", "center", "nowhere.yaml", "--models", str(tmp_path)]) == 2
    assert "no sector model here" in capsys.readouterr().err


def test_seen_patterns_drops_blind_frames():
    from types import SimpleNamespace

    blind = P.blind_px()
    assert blind.shape == (10,) and np.all(blind > 100.0)  # beyond any brick of the circle
    frames = np.full((4, 10), 60.0)
    frames[2, 1] = blind[1]  # frame 2 sees no obstacle in sector 1
    ds = SimpleNamespace(frames=frames, src=np.array([0, 1, 2, 3]), dst=np.array([1, 2, 3, 0]))
    assert P.seen_patterns(ds).tolist() == [True, False, False, True]
    frames[2, 1] = blind[1] - 0.5  # a large but real distance is kept
    assert P.seen_patterns(ds).all()


def test_table1_contact_episodes():
    from anticipation.experiments.p2.table1 import summarise

    def rec(run, contact):
        return {
            "run": run,
            "contact": contact,
            "target": 55.0,
            "initial": 50.0,
            "final": 54.0,
            "n_links": 2,
            "found": True,
            "prediction_mse_per_sector": 1.0,
        }

    # two sequences: runs 0-4 and 0-1; a pinned robot's repeated contacts are one episode
    records = [rec(0, False), rec(1, True), rec(2, True), rec(3, False), rec(4, True)]
    records += [rec(0, True), rec(1, True)]
    rows = summarise(records)
    assert (rows["collisions"], rows["contact_episodes"]) == (5, 3)


def test_table1_standard_errors():
    from anticipation.experiments.p2.table1 import standard_errors, summarise

    def rec(final, links, found=True):
        return {
            "run": 0,
            "contact": False,
            "target": 55.0,
            "initial": 50.0,
            "final": final,
            "n_links": links,
            "found": found,
            "prediction_mse_per_sector": 0.0,
        }

    # 1 exact hit of 4 (|55.2 - 55| < 0.5); the others miss by 1.5, 3 and 6 px
    records = [rec(55.2, 1), rec(56.5, 2), rec(58.0, 1), rec(61.0, 3, found=False)]
    rows, se = summarise(records), standard_errors(records)
    assert rows["exact"] == 25.0
    assert se["exact"] == pytest.approx(100.0 * np.sqrt(0.25 * 0.75 / 4))
    assert se["found"] == pytest.approx(100.0 * np.sqrt(0.75 * 0.25 / 4))
    per_link = np.array([0.04, 2.25 / 2, 9.0, 36.0 / 3])
    assert se["mse_per_link"] == pytest.approx(per_link.std(ddof=1) / 2.0)
    assert se["mean_links"] == pytest.approx(np.std([1, 2, 1], ddof=1) / np.sqrt(3))
    # a row every run agrees on has no spread
    assert standard_errors([rec(55.0, 1)] * 3)["exact"] == 0.0


def test_table1_near_goal_failures():
    from anticipation.experiments.p2.table1 import near_goal_failures

    def rec(initial, final):
        return {"target": 55.0, "initial": initial, "final": final, "n_links": 1, "found": True}

    records = [
        rec(54.6, 54.5),  # started near, moved away: not closer, wrong direction
        rec(55.3, 55.4),  # started near, moved away the other way
        rec(55.8, 55.1),  # started near, closer, right direction
        rec(50.0, 49.0),  # started far, moved away
        rec(50.0, 54.0),  # started far, closer
    ]
    assert near_goal_failures(records) == {
        "runs": 5,
        "runs_starting_near_goal": 3,
        "not_closer": 3,
        "not_closer_starting_near_goal": 2,
        "wrong_direction": 3,
        "wrong_direction_starting_near_goal": 2,
    }


def test_table1_closer_is_p2s_definition():
    """P2 §3.2: "closer to the desired than to the initial value", not "closer than at first"."""
    from anticipation.experiments.p2.table1 import summarise

    def rec(initial, final):
        return {
            "target": 55.0,
            "initial": initial,
            "final": final,
            "n_links": 1,
            "found": True,
            "contact": False,
            "run": 0,
            "prediction_mse_per_sector": 0.0,
        }

    # 50 -> 51: nearer the goal than at the start, but nearer the start than the goal
    # 50 -> 62: past the goal by more than it started away, yet nearer the goal than the start
    rows = summarise([rec(50.0, 51.0), rec(50.0, 62.0)])
    assert rows["closer"] == 50.0 and rows["closer_than_start"] == 50.0
    assert summarise([rec(50.0, 51.0)])["closer"] == 0.0
    assert summarise([rec(50.0, 62.0)])["closer"] == 100.0
    assert summarise([rec(50.0, 62.0)])["closer_than_start"] == 0.0
    assert summarise([rec(50.0, 51.0)])["right_direction"] == 100.0


def test_p2_config_per_scale_matches_the_sizes():
    from anticipation.errors import ConfigError
    from anticipation.experiments.p2 import SIZES, P2Config
    from anticipation.experiments.p2.fig13 import Fig13Config

    for scale in ("tiny", "quick", "paper"):
        cfg = P2Config.for_scale(scale)
        assert cfg.scale == scale and SIZES[scale] == {
            k: v for k, v in cfg.to_json().items() if k != "scale"
        }
    assert Fig13Config.for_scale("tiny").radius_m == p2_fig13.RADIUS_M
    with pytest.raises(ConfigError, match="scale 'huge'; allowed: one of"):
        P2Config.for_scale("huge")


def test_fig10_targets_on_made_up_errors():
    from anticipation.experiments.p2 import fig10

    cfg = fig10.Fig10Config.for_scale("tiny")
    ns = np.arange(1, 8)

    def measured(mse):
        sel = (ns >= 2) & (ns <= 6)
        return {
            "n_series": 3,
            "ns": ns,
            "mse": mse,
            "sem": np.zeros(7),
            "fit": P.linear_fit(ns[sel], mse[sel]),
            "sigma2": float(mse[0]),
            "theory": ns * mse[0],
        }

    bound, linear = fig10.result(cfg, measured(0.3 * ns), []).targets
    assert bound.meets and linear.meets
    bound, linear = fig10.result(cfg, measured(0.4 * ns), []).targets  # 2.8 px² at n = 7
    assert not bound.meets and bound.measured == pytest.approx(2.8)
    wobbly = np.array([0.2, 1.0, 0.2, 1.0, 0.2, 1.0, 0.2])
    assert not fig10.result(cfg, measured(wobbly), []).targets[1].meets
