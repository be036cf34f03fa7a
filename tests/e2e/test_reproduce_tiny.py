"""End to end: ``anticipation reproduce --scale tiny`` over every experiment that exists.

Runs the real command line function on the real experiment modules (whichever of P1, P2 and
P3 are registered) with two workers, then checks ``results.json`` against its schema, the report
files, every figure, that each experiment's declared stages are the training stages it asks for,
and that a second run in one process reuses everything. Part of the default suite (marked ``slow``,
which is not deselected by default); budget: about two minutes on 2 cores.
"""

from __future__ import annotations

import json
from pathlib import Path

import imageio.v3 as iio
import pytest

from anticipation.cli import main
from anticipation.experiments import all_experiments, experiment_modules
from anticipation.experiments.driver.schema import check_results

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> tuple[Path, int, set[str]]:
    out = tmp_path_factory.mktemp("reproduce_tiny")
    expected = set(all_experiments())  # what exists before the run
    # two workers: the declared stages are built ahead, beside the experiments (driver/schedule)
    status = main(["reproduce", "--scale", "tiny", "--out", str(out), "--workers", "2", "--quiet"])
    return out, status, expected


def test_every_experiment_runs_and_results_json_matches_the_schema(tiny_run):
    out, status, expected = tiny_run
    results = json.loads((out / "results.json").read_text())
    check_results(results, source=str(out / "results.json"))
    failures = {i: e["error"] for i, e in results["experiments"].items() if e["status"] != "ok"}
    failures.update({e["module"]: e["error"] for e in results["import_errors"]})
    assert failures == {}, f"failed at tiny scale: {failures}"
    assert status == 0
    assert results["scale"] == "tiny" and results["seed"] == 0
    if not experiment_modules():
        pytest.skip("no experiment module exists yet")
    assert expected <= set(results["experiments"]) <= set(all_experiments())
    for exp_id, entry in results["experiments"].items():
        assert entry["title"], exp_id
        for target in entry["targets"]:
            assert target["target"] and isinstance(target["meets_target"], bool), exp_id


def test_reports_and_figures_exist(tiny_run):
    out, _, _ = tiny_run
    results = json.loads((out / "results.json").read_text())
    page = (out / "report.html").read_text()
    md = (out / "report.md").read_text()
    for exp_id, entry in results["experiments"].items():
        assert f'id="{exp_id}"' in page and f"(`{exp_id}`)" in md
        for figure in entry["figures"]:
            path = out / figure["path"]
            assert path.is_file() and path.stat().st_size > 0, figure["path"]
            assert figure["caption"].strip(), figure["path"]
            if path.suffix == ".gif":  # mental simulations are animated image sequences
                assert iio.improps(path, index=None).shape[0] > 1, figure["path"]


def test_second_run_reuses_every_result(tiny_run):
    out, _, _ = tiny_run
    status = main(["reproduce", "--scale", "tiny", "--out", str(out), "--workers", "1", "--quiet"])
    assert status == 0
    results = json.loads((out / "results.json").read_text())
    assert all(e["cached"] for e in results["experiments"].values())


def test_train_denoiser_measures_the_prediction_noise_of_a_forward_model(tiny_run, tmp_path):
    """``train denoiser --noise-from FORWARD_DIR`` on the tiny run's P1 data and forward model."""
    from anticipation.denoise.patches import PatchDenoiser

    out, _, _ = tiny_run
    data = sorted(out.glob("cache/p1-dataset-*/p1.h5"))
    forward = sorted(out.glob("cache/p1-forward-*/model"))
    if not (data and forward):
        pytest.skip("the tiny run built no P1 dataset or forward model")
    args = ["train", "denoiser", "--data", str(data[0]), "--max-images", "40", "--q", "2"]
    assert main([*args, "--out", str(tmp_path / "den"), "--noise-from", str(forward[0])]) == 0
    den = PatchDenoiser.load(tmp_path / "den")
    assert 0.0 < den.prediction_noise < 1.0
    with pytest.raises(SystemExit) as bad:  # a bounded option: argparse refuses it, status 2
        main([*args, "--out", str(tmp_path / "bad"), "--prediction-noise", "2"])
    assert bad.value.code == 2 and not (tmp_path / "bad").exists()


TRAINING_STAGES = {
    "p1-dataset",
    "p1-forward",
    "p1-forward-transport",
    "p1-neural-gas",
    "p1-denoiser",
    "p2-train-data",
    "p2-test-data",
    "p2-sector-model",
    "p3-models",
}
"""The stages worth building ahead (data and training): every experiment must declare these."""


def test_declared_stages_are_the_training_stages_each_experiment_asks_for(tiny_run):
    """``Experiment.stages`` names exactly the training stages ``run`` asks for (tiny scale).

    A stage declared and never asked for is a build for nothing; one asked for and not declared
    is built inside the experiment, one core while the others wait.
    """
    from anticipation.experiments.base import RunContext
    from anticipation.experiments.driver.runner import TrackedContext
    from anticipation.experiments.stage_tasks import closure

    out, _, _ = tiny_run
    results = json.loads((out / "results.json").read_text())
    experiments = all_experiments()
    for exp_id, entry in results["experiments"].items():
        asked = {(s["stage"], s["key"]) for s in entry["stages"] if not s.get("ahead")}
        ctx = TrackedContext(out_dir=out, scale="tiny", seed=0, progress=False)
        declare = experiments[exp_id].stages
        for task in closure(declare(RunContext(out_dir=out, scale="tiny")) if declare else []):
            task.build(ctx, *task.args)  # every one cached by the run: only its key is logged
        declared = {(s["stage"], s["key"]) for s in ctx.stage_log}
        assert all(s["cached"] for s in ctx.stage_log), exp_id
        assert declared <= asked, f"{exp_id} declares stages it never asks for"
        training = {s for s in asked if s[0] in TRAINING_STAGES}
        assert training <= declared, f"{exp_id} asks for undeclared training stages"
