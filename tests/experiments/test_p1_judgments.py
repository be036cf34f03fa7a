"""P1's judgment experiments (Figs. 9-17) and ``anticipation judge`` on an ideal flat-world
anticipator: scoring, targets, figures and the CLI's output. The learned models are exercised by
the end-to-end run; here the anticipator is a known-good stand-in so that every number can be
predicted."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch

from anticipation.cli import main, p1_judge
from anticipation.experiments.base import RunContext
from anticipation.experiments.p1 import _judgments as J
from anticipation.experiments.p1 import fig10 as p1_fig10
from anticipation.experiments.p1 import fig13 as p1_fig13
from anticipation.experiments.p1 import fig15 as p1_fig15
from anticipation.experiments.p1 import fig16 as p1_fig16
from anticipation.sensing.retina import frontal_sectors_batch

CENTER = (20.25, 19.5)  # the default retina's robot centre (row, col)
PX_PER_M = 20.0
W_EFF = 0.588


class MirroredFlatWorld:
    """Ideal ego-motion of a flat world in the retina's orientation: forward = up, the robot's
    left on the image's right (mirror reversed). Obstacle pixels move as the robot's exact arc in
    2 s dictates and are rendered again (nearest pixel)."""

    def step(self, images, commands):
        out = torch.zeros_like(images)
        for b in range(len(images)):
            rows, cols = np.nonzero(images[b].numpy() > 0.5)
            x = (CENTER[0] - rows) / PX_PER_M
            y = (cols - CENTER[1]) / PX_PER_M
            vl, vr = (float(v) / 1000.0 for v in commands[b])
            w = (vr - vl) / W_EFF
            th, v = 2.0 * w, (vl + vr) / 2
            if abs(w) < 1e-12:
                dx, dy = 2.0 * v, 0.0
            else:
                dx, dy = v / w * math.sin(th), v / w * (1 - math.cos(th))
            px, py = x - dx, y - dy
            nx = math.cos(th) * px + math.sin(th) * py
            ny = -math.sin(th) * px + math.cos(th) * py
            r = np.rint(CENTER[0] - nx * PX_PER_M).astype(int)
            c = np.rint(CENTER[1] + ny * PX_PER_M).astype(int)
            ok = (r >= 0) & (r < 40) & (c >= 0) & (c < 40)
            out[b, r[ok], c[ok]] = 1.0
        return out


def render(points):
    """Image of (forward px, left px) points relative to the robot centre."""
    img = np.zeros((40, 40), dtype=np.float32)
    for fx, ly in points:
        img[int(round(CENTER[0] - fx)), int(round(CENTER[1] + ly))] = 1.0
    return img


def wall(x0, y0, x1, y1):
    n = int(max(abs(x1 - x0), abs(y1 - y0))) + 1
    return [(x0 + (x1 - x0) * t / (n - 1), y0 + (y1 - y0) * t / (n - 1)) for t in range(n)]


def passage(w=8.0):
    return render(wall(4, w, 12, w) + wall(4, -w, 12, -w))


def dead_end(w=8.0, depth=14.0):
    return render(wall(2, w, depth, w) + wall(2, -w, depth, -w) + wall(depth, -w, depth, w))


@pytest.fixture
def flat_world(monkeypatch):
    """Training runs without training: every run is the ideal flat world."""

    def runs(ctx, q=5, denoiser_runs=None):
        labels = ["F1D1", "F1D2"] if ctx.scale != "tiny" else ["F1D1"]
        labels = labels[:denoiser_runs] if denoiser_runs is not None else labels
        return [J.TrainingRun(lab, f"forward-{lab}", f"denoiser-{lab}-q{q}") for lab in labels]

    monkeypatch.setattr(J, "training_runs", runs)
    monkeypatch.setattr(
        J, "forward_only_runs", lambda ctx: [J.TrainingRun("F1", "forward-F1", None)]
    )
    monkeypatch.setattr(J, "load_run", lambda run: MirroredFlatWorld())


def deadend_group(n_pairs=2):
    imgs, labels, names = [], [], []
    for k in range(n_pairs):
        imgs += [dead_end(8.0 + 0.5 * k), passage(8.0 + 0.5 * k)]
        labels += ["dead_end", "passage"]
        names += [f"p1-deadend-{2 * k + 1:02d}", f"p1-deadend-{2 * k + 2:02d}"]
    return J.SceneImages(names, np.stack(imgs), labels, np.full(len(imgs), np.nan), CENTER)


def distance_group():
    imgs, names, dist = [], [], []
    for setup in (1, 2):
        for cm in range(30, 86, 10):
            front = cm / 100 * PX_PER_M + 3.0  # the robot's front lies 3 px ahead of its centre
            imgs.append(render(wall(front, -3, front, 3)))
            names.append(f"p1-distance-setup{setup}-{cm}cm")
            dist.append(cm / 100)
    return J.SceneImages(names, np.stack(imgs), [None] * len(imgs), np.array(dist), CENTER)


def test_the_flat_world_reads_correctly_through_the_retina_sectors():
    # mirror convention: an obstacle on the robot's right is on the image's left
    img = render(wall(2, -5, 10, -5))
    left, front, right = frontal_sectors_batch(img[None], CENTER)[0]
    assert right < left and right < 8


def test_fig13_scores_verdicts_and_writes_figures(tmp_path, flat_world, monkeypatch):
    monkeypatch.setattr(J, "observe_group", lambda ctx, group: deadend_group())
    ctx = RunContext(tmp_path, scale="quick", progress=False)
    res = p1_fig13.run(ctx)
    assert res.values["errors_per_run"] == [0, 0]
    assert res.values["runs_all_correct"] == 2
    # only 4 setups here: the target needs all 16
    assert not res.targets[0].meets
    table = res.tables["classification per setup and training run"]
    assert [r["F1D1 verdict"] for r in table] == ["dead_end", "passage"] * 2
    assert res.values["steps_total"]["per_run"][0] == sum(r["F1D1 steps"] for r in table)
    alone = res.values["forward_alone"]
    assert alone["runs"] == ["F1"] and alone["errors_per_run"] == [0]
    assert alone["runs_all_correct"] == 1 and alone["misclassified"] == {"F1": []}
    assert [r["F1 alone verdict"] for r in table] == ["dead_end", "passage"] * 2
    for fig in res.figures:
        assert (tmp_path / fig.path).stat().st_size > 0
    json.dumps(res.to_json())


def test_fig13_needs_all_16_right_in_5_of_6_runs_scaled(tmp_path, flat_world, monkeypatch):
    class StandStill:  # never meets a stop condition: every verdict undecided, i.e. wrong
        def step(self, images, commands):
            return images.clone()

    assert [p1_fig13.runs_needed(n) for n in (1, 2, 6)] == [1, 2, 5]
    monkeypatch.setattr(J, "observe_group", lambda ctx, group: deadend_group(8))
    ctx = RunContext(tmp_path, scale="quick", progress=False)
    res = p1_fig13.run(ctx)
    assert res.values["errors_per_run"] == [0, 0]
    target, gated = res.targets
    assert target.meets and target.measured == {"runs all correct": 2, "runs": 2, "setups": 16}
    assert gated.meets and gated.measured == {"runs all correct": 2, "runs": 2}
    assert "novelty-gated" in gated.description and "0.999" in gated.caveat
    assert res.values["novelty_gate"]["runs"] == ["F1D1g", "F1D2g"]
    assert target.description.startswith("all 16 setups classified correctly in >= 2 of 2")
    assert target.paper == "4 of 6 runs"
    # one of the two runs wrong: 1 of 2 is below ceil(5 * 2 / 6) = 2
    monkeypatch.setattr(
        J, "load_run", lambda run: StandStill() if run.label == "F1D2" else MirroredFlatWorld()
    )
    res = p1_fig13.run(RunContext(tmp_path / "b", scale="quick", progress=False))
    assert res.values["runs_all_correct"] == 1 and not res.targets[0].meets
    # the forward model alone (no denoiser) is reported beside the target, never in it
    monkeypatch.setattr(
        J, "load_run", lambda run: StandStill() if run.denoiser is None else MirroredFlatWorld()
    )
    res = p1_fig13.run(RunContext(tmp_path / "c", scale="quick", progress=False))
    assert res.targets[0].meets
    assert res.values["forward_alone"]["errors_per_run"] == [16]
    assert res.values["forward_alone"]["misclassified"]["F1"] == list(range(1, 17))
    # the gated runs are judged apart from P1's: only their own target fails
    monkeypatch.setattr(
        J,
        "load_run",
        lambda run: StandStill() if run.novelty_quantile is not None else MirroredFlatWorld(),
    )
    res = p1_fig13.run(RunContext(tmp_path / "d", scale="quick", progress=False))
    assert res.targets[0].meets and not res.targets[1].meets
    assert res.values["novelty_gate"]["errors_per_run"] == [16, 16]


def test_fig13_counts_misclassifications_by_class(tmp_path, flat_world, monkeypatch):
    group = deadend_group()
    wrong = J.SceneImages(
        group.names,
        group.images,
        ["passage", "dead_end", "dead_end", "passage"],
        group.distances_m,
        CENTER,
    )
    monkeypatch.setattr(J, "observe_group", lambda ctx, g: wrong)
    res = p1_fig13.run(RunContext(tmp_path, scale="quick", progress=False))
    assert res.values["misclassified"]["F1D1"] == {"dead_end": [2], "passage": [1], "undecided": []}
    assert res.values["errors_per_run"] == [2, 2]


def test_score_rejects_unknown_labels():
    with pytest.raises(Exception, match="setup 1 has label None"):
        p1_fig13.score(["passage"], [None])


def test_fig10_slope_matches_the_ideal_world(tmp_path, flat_world, monkeypatch):
    monkeypatch.setattr(J, "observe_group", lambda ctx, group: distance_group())
    res = p1_fig10.run(RunContext(tmp_path, scale="quick", progress=False))
    for s in (1, 2):
        v = res.values[f"setup{s}"]
        # the ideal world moves exactly 2 px (10 cm) per step: 10 steps per metre
        assert v["slope_steps_per_m"] == pytest.approx(10.0, abs=0.8)
        assert v["steps_min"] == v["steps_max"]
    assert all(t.meets for t in res.targets)
    assert [t.description for t in res.targets[:2]] == [
        "setup 1: the least-squares line of mean steps over distance has R² >= 0.97",
        "setup 1: that line's slope within ±15% of the expected 10 steps/m",
    ]
    # both setups see the same wall at the same distances: no extra step anywhere
    extra = res.values["setup2_extra_steps"]
    assert extra["far"] == 0.0 and extra["near"] == 0.0
    names = {f.path.split("/")[-1] for f in res.figures}
    assert {"p1_fig10_distance.png", "p1_fig9_approach.png", "p1_fig9_approach.gif"} <= names


def test_fig10_r_squared_and_slope_targets_can_fail():
    d = np.linspace(0.2, 0.85, 14)
    assert p1_fig10.r_squared(d, 10 * d + 3) == pytest.approx(1.0)
    wobbly = 10 * d + np.where(np.arange(14) % 2, 1.0, -1.0)  # ±1 step around the line
    assert p1_fig10.r_squared(d, wobbly) < p1_fig10.Fig10Config().min_r2
    assert np.isnan(p1_fig10.r_squared(d[:2], d[:2]))
    for scale in ("tiny", "quick", "paper"):
        cfg = p1_fig10.Fig10Config.for_scale(scale)
        assert cfg.slope_tolerance == 0.15 and cfg.min_r2 == 0.97


def test_fig10_extra_steps_of_setup2_at_far_distances():
    d1 = np.arange(0.20, 0.851, 0.05)
    d2 = np.arange(0.225, 0.826, 0.05)
    m2 = 10 * d2 + (d2 >= p1_fig10.FAR_M)  # one more step from 60 cm on
    assert p1_fig10.Fig10Config.for_scale("paper").far_m == p1_fig10.FAR_M == 0.60
    out = p1_fig10.extra_steps(d1, 10 * d1, d2, m2)
    assert out["far"] == pytest.approx(1.0) and out["near"] == pytest.approx(0.0)
    assert len(out["per_distance"]) == len(d2)
    # a setup-1 distance where every run was capped drops out of the interpolation
    m1 = 10 * d1
    m1[-1] = np.nan
    out = p1_fig10.extra_steps(d1, m1, d2, m2)
    assert max(d for d, _ in out["per_distance"]) < d1[-2] + 1e-9


def test_fig15_sweeps_q_and_counts_errors_per_class(tmp_path, flat_world, monkeypatch):
    monkeypatch.setattr(J, "observe_group", lambda ctx, group: deadend_group())
    res = p1_fig15.run(RunContext(tmp_path, scale="quick", progress=False))
    qs = list(p1_fig15.Fig15Config.for_scale("quick").qs)
    assert res.values["q"] == qs
    assert res.values["runs_per_q"] == 1  # one denoiser training per q at quick scale
    n_q = len(qs)
    assert res.values["dead_end"]["mean"] == [0.0] * n_q
    assert res.values["passage"]["max"] == [0.0] * n_q
    good, q0_pattern, big_q_pattern, *gated = res.targets
    assert good.meets
    # an ideal world makes no errors at any q: neither of P1's patterns shows
    assert not q0_pattern.meets and not big_q_pattern.meets
    # the same denoisers with the novelty gate (beyond P1): three targets of their own
    assert res.values["novelty_gate"]["dead_end"]["mean"] == [0.0] * n_q
    assert [t.meets for t in gated] == [True, False, False]
    assert all(t.caveat.startswith("beyond P1: denoiser novelty gate") for t in gated)


def _sweep(qs, dead, passage):
    return {"dead_end": {"mean": dead}, "passage": {"mean": passage}}


def test_fig15_targets_check_p1s_pattern_over_every_q_in_1_to_5():
    qs = [0, 1, 2, 3, 4, 5, 20]
    dead = [3.0, 1.0, 0.5, 0.0, 0.0, 0.5, 0.0]
    passage = [0.0, 0.0, 0.0, 1.0, 0.0, 0.5, 4.0]
    good, q0, big = p1_fig15.q_targets(qs, _sweep(qs, dead, passage))
    assert good.meets and q0.meets and big.meets
    assert q0.measured == {"q = 0": 3.0, "highest at q = 1..5": 1.0}
    # one q in 1..5 as bad as q = 0 / q = 20: the patterns fail; errors above 1: the first
    dead[2], passage[4] = 3.0, 4.0
    good, q0, big = p1_fig15.q_targets(qs, _sweep(qs, dead, passage))
    assert not good.meets and not q0.meets and not big.meets
    # a grid without q = 4 cannot show "every q in 1..5"
    qs4 = [0, 1, 2, 3, 5, 20]
    sweep = _sweep(qs4, [3.0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 4.0])
    targets = p1_fig15.q_targets(qs4, sweep)
    assert not any(t.meets for t in targets)
    assert targets[0].measured["q not measured"] == [4]
    # the largest q must lie beyond 5
    qs5 = [0, 1, 2, 3, 4, 5]
    assert not p1_fig15.q_targets(qs5, _sweep(qs5, [3.0] + [0] * 5, [0] * 6))[2].meets


def test_fig16_sweeps_depth_and_times_both_orders(tmp_path, flat_world, monkeypatch):
    monkeypatch.setattr(J, "observe_group", lambda ctx, group: deadend_group(1))
    res = p1_fig16.run(RunContext(tmp_path, scale="tiny", progress=False))
    v = res.values
    depths = list(p1_fig16.Fig16Config.for_scale("tiny").depths)
    assert v["depths"] == depths
    cmp = v["depth_first_vs_level"]
    assert cmp["same_verdicts_and_counts"]
    assert cmp["steps_depth_first"] == cmp["steps_level"] <= cmp["computed_level"]
    # more depth never reduces the depth-first work on a dead end
    assert v["steps_total"]["mean"] == sorted(v["steps_total"]["mean"])
    shown = depths[-1]
    assert v[f"steps_total_depth{shown}_per_run"] == [v[f"steps_total_depth{shown}"]["max"]]
    # tiny scale measures no depth in 9..12: neither target can be met; the software check
    # (batched == depth-first) is a value, not a target
    assert len(res.targets) == 4 and not any(t.meets for t in res.targets)
    assert res.targets[0].measured["depths not swept"] == [9, 10, 11, 12]
    assert all("novelty-gated" in t.description for t in res.targets[2:])
    assert any(f.path.endswith("p1_fig17_search.gif") for f in res.figures)
    # the forward model alone searched the same tree: the same errors as its flat-world run
    alone = v["forward_alone"]
    assert alone["runs"] == ["F1"] and alone["errors"] == v["errors"]
    assert alone["computed_steps_sweep"] == v["computed_steps_sweep"]
    gated = v["novelty_gate"]
    assert gated["runs"] == ["F1D1g"] and gated["errors"] == v["errors"]


def test_fig16_targets_need_every_depth_9_to_12_and_higher_errors_outside():
    depths = [4, 8, 9, 10, 11, 12, 14]
    errors = [3.0, 1.5, 0.5, 0.0, 0.3, 0.8, 2.0]
    every, outside = p1_fig16.depth_targets(depths, errors)
    assert every.meets and outside.meets
    # one depth in 9..12 at 1.0: "< 1 at every depth" fails; the outside ones still exceed it
    every, outside = p1_fig16.depth_targets(depths, [3.0, 1.5, 0.5, 1.0, 0.3, 0.8, 2.0])
    assert not every.meets and outside.meets
    # a depth outside as good as one inside: not "higher outside"
    every, outside = p1_fig16.depth_targets(depths, [3.0, 0.5, 0.5, 0.0, 0.3, 0.8, 2.0])
    assert every.meets and not outside.meets
    # nothing swept above 12 (or a depth of 9..12 missing): not met
    assert not p1_fig16.depth_targets(depths[:-1], errors[:-1])[1].meets
    short = [4, 9, 10, 12, 14]
    assert not any(t.meets for t in p1_fig16.depth_targets(short, [3, 0, 0, 0, 3]))
    # "some depth" (the old check) would pass here; "every depth" does not
    assert not p1_fig16.depth_targets(depths, [3.0, 1.5, 0.5, 1.2, 1.3, 1.4, 2.0])[0].meets


# --- the command line ------------------------------------------------------------------------
@pytest.fixture
def cli_world(monkeypatch):
    class FakeScene:
        label, distance_m = "passage", None

    class FakeRetina:
        robot_center = CENTER

    image = passage()
    monkeypatch.setattr(
        p1_judge, "observe_retina", lambda path, seed: (FakeScene(), FakeRetina(), image)
    )
    monkeypatch.setattr(p1_judge, "load_anticipator", lambda models: MirroredFlatWorld())


@pytest.mark.parametrize("plan", ["avoid", "search"])
def test_cli_dead_end_json(tmp_path, cli_world, capsys, plan):
    seq = tmp_path / "seq.npz"
    rc = main(
        [
            "judge",
            "dead-end",
            "scene.yaml",
            "--models",
            str(tmp_path),
            "--plan",
            plan,
            "--max-depth",
            "4",
            "--json",
            "--save-sequence",
            str(seq),
        ]
    )
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["verdict"] == "passage" and out["plan"] == plan
    assert out["steps"] >= 1 and out["sequence"] == str(seq)
    data = np.load(seq)
    assert data["images"].shape == (len(data["commands"]) + 1, 40, 40)
    assert data["sectors"].shape == (len(data["images"]), 3)
    assert out["ground_truth"]["label"] == "passage"


def test_cli_distance_text_and_gif(tmp_path, cli_world, capsys):
    gif = tmp_path / "approach.gif"
    rc = main(
        ["judge", "distance", "s.yaml", "--models", str(tmp_path), "--save-sequence", str(gif)]
    )
    assert rc == 0
    text = capsys.readouterr().out
    assert "prediction steps" in text and gif.stat().st_size > 0


def test_cli_rejects_a_models_dir_without_forward(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(
        p1_judge, "observe_retina", lambda path, seed: (None, None, np.zeros((40, 40)))
    )
    rc = main(["judge", "distance", "s.yaml", "--models", str(tmp_path)])
    assert rc == 2
    assert f"{tmp_path}: no 'forward/' model directory" in capsys.readouterr().err


def test_cli_rejects_bad_depth(capsys):
    with pytest.raises(SystemExit):
        main(["judge", "dead-end", "s.yaml", "--models", "m", "--max-depth", "-1"])
    assert "must be an integer >= 0" in capsys.readouterr().err


def test_indistinguishable_pairs_flags_twins_of_different_labels():
    a, b = dead_end(), passage()
    images = np.stack([a, a + 0.2 * (b > 0), b, a])
    labels = ["dead_end", "passage", "passage", "dead_end"]
    # 1 and 2 differ by < 0.5 everywhere; 4 equals 1 but has the same label
    assert p1_fig13.indistinguishable_pairs(images, labels) == [[1, 2], [2, 4]]


# --- the command line on a real (tiny, untrained) model and a shipped scene ---------------------
@pytest.fixture(scope="module")
def tiny_models(tmp_path_factory):
    """A real but untrained forward model (a denoiser fit costs ~10 s here; its loading is
    checked separately below)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from _p1_synthetic import make_dataset
    from anticipation.models.pixel_mlp import PixelForwardModel

    ds = make_dataset(np.random.default_rng(0), n_sequences=8, steps=3)
    root = tmp_path_factory.mktemp("models")
    PixelForwardModel(n_hidden=2, epochs=0, progress=False).fit(ds).save(root / "forward")
    return root


def test_load_anticipator_takes_the_denoiser_when_present(tiny_models, tmp_path, monkeypatch):
    import shutil

    from anticipation.denoise import patches

    assert p1_judge.load_anticipator(tiny_models).denoiser is None
    root = tmp_path / "m"
    shutil.copytree(tiny_models / "forward", root / "forward")
    (root / "denoiser").mkdir()
    seen = []
    monkeypatch.setattr(patches.PatchDenoiser, "load", classmethod(lambda cls, p: seen.append(p)))
    p1_judge.load_anticipator(root)
    assert seen == [root / "denoiser"]


def test_cli_on_a_tiny_model_and_a_shipped_scene(tiny_models, tmp_path, capsys):
    from anticipation.world.scene import shipped_scene_paths

    scene = sorted(shipped_scene_paths("p1-deadend"))[0]
    args = ["judge", "dead-end", str(scene), "--models", str(tiny_models), "--json"]
    outs = []
    for extra in ([], ["--plan", "search", "--max-depth", "2"]):
        assert main(args + extra + ["--save-sequence", str(tmp_path / "s.gif")]) == 0
        outs.append(json.loads(capsys.readouterr().out))
    for out in outs:
        assert out["verdict"] in ("dead_end", "passage", None)
        assert isinstance(out["steps"], int) and out["steps"] >= 0
        assert out["ground_truth"]["label"] == "dead_end"
    assert outs[1]["plan"] == "search" and outs[1]["computed_steps"] >= outs[1]["steps"]
    # the same scene and seed give the same judgment
    assert main(args) == 0
    again = json.loads(capsys.readouterr().out)
    assert (again["verdict"], again["steps"]) == (outs[0]["verdict"], outs[0]["steps"])


def test_fig10_with_an_anticipator_that_never_arrives(tmp_path, flat_world, monkeypatch):
    class StandStill:
        def step(self, images, commands):
            return images.clone()

    monkeypatch.setattr(J, "observe_group", lambda ctx, group: distance_group())
    monkeypatch.setattr(J, "load_run", lambda run: StandStill())
    res = p1_fig10.run(RunContext(tmp_path, scale="quick", progress=False))
    v = res.values["setup1"]
    assert v["undecided"] == 2 * len(v["distance_m"])
    assert all(np.isnan(v["steps_mean"]))
    assert not any(t.meets for t in res.targets)
    json.dumps(res.to_json(), allow_nan=False)


def test_column_stats_ignores_capped_runs():
    mean, lo, hi = p1_fig10.column_stats(np.array([[1.0, np.nan, np.nan], [3.0, 4.0, np.nan]]))
    np.testing.assert_array_equal(mean[:2], [2.0, 4.0])
    np.testing.assert_array_equal(lo[:2], [1.0, 4.0])
    np.testing.assert_array_equal(hi[:2], [3.0, 4.0])
    assert np.isnan(mean[2]) and np.isnan(lo[2]) and np.isnan(hi[2])


def test_pick_frames_and_annotate():
    assert J.pick_frames(5, 12) == [0, 1, 2, 3, 4]
    picked = J.pick_frames(61, 12)
    assert picked[0] == 0 and picked[-1] == 60 and len(picked) == 12
    img = passage()
    rgb = J.annotate(img, CENTER, np.array([5.0, 10.0, 15.0]), scale=4)
    assert rgb.shape == (160, 160, 3) and rgb.dtype == np.uint8
    # obstacle pixels are black, free floor white, the sector arcs red
    assert (rgb[..., 0] > 200).any() and (rgb.reshape(-1, 3) == [220, 0, 0]).all(axis=1).any()
