"""The reproduce loop with toy experiments: caching, recompute on change, failures, schema."""

from __future__ import annotations

import copy
import importlib.util
import json
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from anticipation.cli import main
from anticipation.errors import ConfigError, ExperimentError
from anticipation.experiments import base
from anticipation.experiments.base import Experiment, ExperimentResult, RunContext, register
from anticipation.experiments.driver import reproduce as rep
from anticipation.experiments.driver.reproduce import reproduce, select_experiments
from anticipation.experiments.driver.schema import RESULTS_SCHEMA, check_results, validate

# A toy experiment module, written to disk so that a test can change its parameters the way a
# researcher would: by editing the source. Two stages: data (depends on N) and a model
# (depends on the data and on LR); every build appends a line to OUT/builds.log.
TOY_SOURCE = '''
"""A toy experiment for the reproduce tests."""
import json

import numpy as np

from anticipation.experiments.base import ExperimentResult, Figure, Target

N = {n}
LR = {lr}


def _log(ctx, what):
    with open(ctx.out_dir / "builds.log", "a") as f:
        f.write(what + "\\n")


def _noisy_square(x, seed):
    return float(x * x + np.random.default_rng(seed).normal())


def run(ctx):
    def build_data(tmp):
        _log(ctx, "data")
        np.save(tmp / "x.npy", np.arange(N, dtype=float))

    data = ctx.artifact("toy.data", {{"n": N}}, build_data)

    def build_model(tmp):
        _log(ctx, "model")
        x = np.load(data / "x.npy")
        (tmp / "model.json").write_text(json.dumps({{"w": float(LR * x.sum())}}))

    model = ctx.artifact("toy.model", {{"data": data, "lr": LR}}, build_model)
    w = json.loads((model / "model.json").read_text())["w"]
    seeds = [ctx.seed_for("toy", i) for i in range(3)]
    noisy = ctx.map(_noisy_square, [1.0, 2.0, 3.0], seeds, desc="toy sweep")
    path, rel = ctx.figure_path("toy_curve.png")
    import imageio.v3 as iio

    iio.imwrite(path, np.full((8, 12, 3), 200, dtype=np.uint8))
    return ExperimentResult(
        id=ctx_id(),
        title="Toy: a weight",
        values={{"w": w, "noisy": noisy, "scale": ctx.scale}},
        paper={{"w": 1.0}},
        targets=[Target("w > 0", w, w > 0, paper=1.0), Target("w > 1e9", w, w > 1e9)],
        figures=[Figure(rel, "The paper showed a curve; this run shows a flat image.")],
        tables={{"runs": [{{"run": 1, "w": w, "w (paper)": 1.0}}]}},
    )


def ctx_id():
    return "p3.toy"
'''


def load_toy(path: Path, n: int = 5, lr: float = 0.5, name: str = "toy_experiment_module"):
    """Write the toy module with parameters ``n``, ``lr``; (re)import it; return it."""
    path.write_text(TOY_SOURCE.format(n=n, lr=lr))
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def boom(ctx: RunContext) -> ExperimentResult:
    raise ValueError("the simulated robot fell off the table")


def wrong_type(ctx: RunContext):
    return {"not": "a result"}


def wrong_id(ctx: RunContext) -> ExperimentResult:
    return ExperimentResult("p1.other", "wrong id")


def missing_figure(ctx: RunContext) -> ExperimentResult:
    from anticipation.experiments.base import Figure

    return ExperimentResult("p1.nofig", "no figure", figures=[Figure("figures/none.png", "x")])


@pytest.fixture
def registry(monkeypatch):
    """An empty experiment registry and no experiment modules to discover, restored after."""
    monkeypatch.setattr(base, "_REGISTRY", {})
    monkeypatch.setattr(rep, "experiment_modules", lambda: [])
    return base._REGISTRY


@pytest.fixture
def toy(tmp_path, registry, monkeypatch):
    module_path = tmp_path / "toy_experiment_module.py"
    monkeypatch.setitem(sys.modules, "toy_experiment_module", None)  # removed again after
    return module_path


def _run(out, **kwargs):
    kwargs.setdefault("scale", "tiny")
    kwargs.setdefault("workers", 1)
    kwargs.setdefault("progress", False)
    return reproduce(out, **kwargs)


def builds(out: Path) -> list[str]:
    log = out / "builds.log"
    return log.read_text().split() if log.exists() else []


def stages(entry) -> dict[str, bool]:
    return {s["stage"]: s["cached"] for s in entry["stages"]}


# ------------------------------------------------------------------------------- caching


def register_toy(module_path: Path, **params):
    """Rewrite the toy with ``params`` and register its ``run`` under ``p3.toy``."""
    module = load_toy(module_path, **params)
    base._REGISTRY.clear()
    register(Experiment("p3.toy", "p3", "Toy: a weight", module.run))
    return module


def test_second_run_reuses_every_stage_and_the_result(tmp_path, toy):
    register_toy(toy)
    out = tmp_path / "run"
    first = _run(out)
    entry = first.results["experiments"]["p3.toy"]
    assert first.ok and entry["status"] == "ok" and not entry["cached"]
    assert stages(entry) == {"toy.data": False, "toy.model": False}
    assert builds(out) == ["data", "model"]

    second = _run(out)
    entry2 = second.results["experiments"]["p3.toy"]
    assert entry2["cached"] and builds(out) == ["data", "model"]
    assert entry2["values"] == entry["values"]
    assert entry2["computed_seconds"] == entry["computed_seconds"]

    # --rerun reruns the experiment, but its stages stay cached.
    third = _run(out, rerun=True)
    entry3 = third.results["experiments"]["p3.toy"]
    assert not entry3["cached"] and stages(entry3) == {"toy.data": True, "toy.model": True}
    assert builds(out) == ["data", "model"]
    assert entry3["values"] == entry["values"]


def test_changed_parameter_recomputes_exactly_what_depends_on_it(tmp_path, toy):
    out = tmp_path / "run"
    register_toy(toy, n=5, lr=0.5)
    w0 = _run(out).results["experiments"]["p3.toy"]["values"]["w"]
    assert builds(out) == ["data", "model"]

    register_toy(toy, n=5, lr=0.25)  # the model depends on LR, the data does not
    entry = _run(out).results["experiments"]["p3.toy"]
    assert not entry["cached"]  # the module's source changed: the result is recomputed
    assert stages(entry) == {"toy.data": True, "toy.model": False}
    assert builds(out) == ["data", "model", "model"]
    assert entry["values"]["w"] == pytest.approx(w0 / 2)

    register_toy(toy, n=6, lr=0.25)  # both depend on N
    entry = _run(out).results["experiments"]["p3.toy"]
    assert stages(entry) == {"toy.data": False, "toy.model": False}
    assert builds(out) == ["data", "model", "model", "data", "model"]

    register_toy(toy, n=5, lr=0.5)  # back to the first parameters: everything is still there
    entry = _run(out).results["experiments"]["p3.toy"]
    assert entry["cached"] and entry["values"]["w"] == w0
    assert len(builds(out)) == 5


def test_seed_and_scale_are_part_of_every_key(tmp_path, toy):
    register_toy(toy)
    out = tmp_path / "run"
    a = _run(out, seed=0).results["experiments"]["p3.toy"]
    b = _run(out, seed=1).results["experiments"]["p3.toy"]
    c = _run(out, seed=0, scale="quick").results["experiments"]["p3.toy"]
    assert not b["cached"] and not any(stages(b).values())
    assert not c["cached"] and not any(stages(c).values())
    assert c["values"]["scale"] == "quick"
    assert a["values"]["noisy"] != b["values"]["noisy"]  # per-task seeds follow the run seed
    assert builds(out) == ["data", "model"] * 3


def test_artifact_keys_survive_moving_the_output_directory(tmp_path):
    one = RunContext(out_dir=tmp_path / "one", seed=3, scale="tiny")
    two = RunContext(out_dir=tmp_path / "two", seed=3, scale="tiny")
    up1 = one.cache_dir / "toy.data-0123456789abcdef"
    up2 = two.cache_dir / "toy.data-0123456789abcdef"
    assert one.artifact_key("m", {"data": up1, "lr": 1}) == two.artifact_key(
        "m", {"data": up2, "lr": 1}
    )
    assert one.artifact_key("m", {"data": str(up1)}) == two.artifact_key("m", {"data": up2})
    assert one.artifact_key("m", {"lr": 1}) != one.artifact_key("m", {"lr": 2})
    assert one.artifact_key("m", {"lr": 1}) != one.artifact_key("n", {"lr": 1})
    quick = RunContext(out_dir=tmp_path / "one", seed=3, scale="quick")
    assert one.artifact_key("m", {"lr": 1}) != quick.artifact_key("m", {"lr": 1})


def test_deleted_figure_makes_the_stored_result_invalid(tmp_path, toy):
    register_toy(toy)
    out = tmp_path / "run"
    _run(out)
    (out / "figures" / "toy_curve.png").unlink()
    entry = _run(out).results["experiments"]["p3.toy"]
    assert not entry["cached"] and (out / "figures" / "toy_curve.png").is_file()
    assert stages(entry) == {"toy.data": True, "toy.model": True}


def test_interrupted_stage_leaves_no_partial_file_and_the_next_run_resumes(tmp_path, registry):
    out = tmp_path / "run"
    calls = []

    def interrupted(ctx):
        ctx.artifact("toy.data", {"n": 1}, lambda tmp: (tmp / "x.txt").write_text("done"))

        def build(tmp):
            calls.append("model")
            (tmp / "half.bin").write_bytes(b"\0" * 1000)
            if len(calls) == 1:
                raise KeyboardInterrupt  # Ctrl-C in the middle of writing the model

        ctx.artifact("toy.model", {"n": 1}, build)
        return ExperimentResult("p2.ctrlc", "Ctrl-C")

    register(Experiment("p2.ctrlc", "p2", "Ctrl-C", interrupted))
    with pytest.raises(KeyboardInterrupt):
        _run(out)
    leftovers = sorted(p.relative_to(out).as_posix() for p in out.rglob("*"))
    (data_dir,) = [p for p in leftovers if p.startswith("cache/toy.data-") and p.count("/") == 1]
    assert leftovers == ["cache", data_dir, f"{data_dir}/.complete", f"{data_dir}/x.txt"]
    assert not (out / "results.json").exists() and not (out / "report.html").exists()

    entry = _run(out).results["experiments"]["p2.ctrlc"]
    assert entry["status"] == "ok" and stages(entry) == {"toy.data": True, "toy.model": False}
    assert calls == ["model", "model"]


def test_stage_seconds_exclude_nested_stages(tmp_path, registry):
    import time

    def nested(ctx):
        def outer(tmp):
            ctx.artifact("inner", {}, lambda t: time.sleep(0.2))
            time.sleep(0.05)

        ctx.artifact("outer", {}, outer)
        return ExperimentResult("p1.nested", "nested")

    register(Experiment("p1.nested", "p1", "nested", nested))
    res = _run(tmp_path / "run").results
    seconds = res["seconds"]["stages"]
    assert seconds["inner"] >= 0.2 and 0.05 <= seconds["outer"] < 0.2
    assert res["seconds"]["experiments"]["p1.nested"] >= 0.25


# ------------------------------------------------------------------------------- failures


def test_failing_experiment_is_recorded_and_the_run_goes_on(tmp_path, toy):
    register_toy(toy)
    register(Experiment("p1.boom", "p1", "Boom", boom))
    register(Experiment("p1.type", "p1", "Wrong type", wrong_type))
    register(Experiment("p1.id", "p1", "Wrong id", wrong_id))
    register(Experiment("p1.nofig", "p1", "No figure", missing_figure))
    out = tmp_path / "run"
    outcome = _run(out)
    assert outcome.failed == ["p1.boom", "p1.id", "p1.nofig", "p1.type"]  # report order
    doc = json.loads(outcome.results_path.read_text())
    check_results(doc)
    assert list(doc["experiments"]) == ["p1.boom", "p1.id", "p1.nofig", "p1.type", "p3.toy"]
    failed = doc["experiments"]["p1.boom"]
    assert failed["status"] == "failed"
    assert failed["error"] == "ValueError: the simulated robot fell off the table"
    assert "in boom" in failed["traceback"] and failed["meets_target"] is None
    errors = {i: doc["experiments"][i]["error"] for i in ("p1.type", "p1.id", "p1.nofig")}
    assert "run() returned dict; it must return an" in errors["p1.type"]
    assert "with id 'p1.other'; it must be the registered id 'p1.id'" in errors["p1.id"]
    assert "figure file 'figures/none.png' was not written" in errors["p1.nofig"]
    assert doc["experiments"]["p3.toy"]["status"] == "ok"
    assert doc["summary"] == {
        "experiments": 5,
        "ok": 1,
        "failed": 4,
        "targets": 2,
        "met": 1,
        "missed": 1,
        "software_checks": 0,
        "software_checks_met": 0,
    }
    report = (out / "report.html").read_text()
    assert "FAILED" in report and "the simulated robot fell off the table" in report
    assert "FAILED" in (out / "report.md").read_text()
    # A failed experiment is not stored: the next run tries it again.
    again = _run(out)
    assert not again.results["experiments"]["p1.boom"]["cached"]
    assert again.results["experiments"]["p3.toy"]["cached"]


def test_cli_exits_non_zero_when_an_experiment_failed(tmp_path, toy, capsys):
    register_toy(toy)
    args = ["reproduce", "--scale", "tiny", "--out", str(tmp_path / "run"), "--workers", "1"]
    assert main([*args, "--quiet"]) == 0
    assert "targets met 1/2" in capsys.readouterr().out
    register(Experiment("p1.boom", "p1", "Boom", boom))
    assert main([*args, "--quiet"]) == 1
    captured = capsys.readouterr()
    assert "failed: p1.boom (see the report)" in captured.err
    assert main([*args, "--quiet", "--only", "p3"]) == 0
    assert main([*args, "--only", "p9"]) == 2
    assert "reproduce: only 'p9'; allowed: a paper or a registered experiment id: p1, p2, p3, " in (
        capsys.readouterr().err
    )


def test_ctrl_c_in_the_cli_exits_130_and_writes_nothing(tmp_path, registry, capsys):
    def interrupted(ctx):
        raise KeyboardInterrupt

    register(Experiment("p1.ctrlc", "p1", "Ctrl-C", interrupted))
    out = tmp_path / "run"
    assert main(["reproduce", "--scale", "tiny", "--out", str(out), "--workers", "1"]) == 130
    assert "interrupted; the temporary files" in capsys.readouterr().err
    assert not (out / "results.json").exists() and not (out / "report.html").exists()


SLOW_RUN = """
import sys, time
from anticipation.experiments.driver import reproduce as rep
from anticipation.experiments.base import Experiment, ExperimentResult, register

rep.experiment_modules = lambda: []


def run(ctx):
    def build(tmp):
        (tmp / "half.bin").write_bytes(b"0" * 1000)
        print("building", flush=True)
        time.sleep(60)

    ctx.artifact("slow", {}, build)
    return ExperimentResult("p1.slow", "slow")


register(Experiment("p1.slow", "p1", "slow", run))
from anticipation.cli import main

sys.exit(main(["reproduce", "--scale", "tiny", "--out", sys.argv[1], "--workers", "1"]))
"""


def test_sigterm_is_handled_like_ctrl_c(tmp_path):
    import signal
    import subprocess

    script = tmp_path / "slow_run.py"
    script.write_text(SLOW_RUN)
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, str(script), str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout.readline().strip() == "building"
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "interrupted; the temporary files" in err
    assert sorted(p.name for p in out.rglob("*")) == ["cache"]


def test_module_that_fails_to_import_is_a_failure_of_its_paper(tmp_path, registry, monkeypatch):
    monkeypatch.setattr(rep, "experiment_modules", lambda: ["p2.does_not_exist_xyz"])
    register(Experiment("p1.ok", "p1", "ok", lambda ctx: ExperimentResult("p1.ok", "ok")))
    outcome = _run(tmp_path / "run", progress=False)
    assert outcome.failed == ["import:anticipation.experiments.p2.does_not_exist_xyz"]
    error = outcome.results["import_errors"][0]
    assert error["error"].startswith("ModuleNotFoundError")
    assert "p2.does_not_exist_xyz" in (tmp_path / "run" / "report.md").read_text()
    # Restricted to p1, the broken p2 module is not this run's business.
    assert _run(tmp_path / "run", only="p1").ok


# ------------------------------------------------------------------------------- selection


def _exp(exp_id: str) -> Experiment:
    return Experiment(exp_id, exp_id[:2], exp_id, boom)


def test_select_by_paper_and_id_in_report_order():
    names = ["p3.fig4", "p1.fig7", "p2.table1", "p2.fig10", "p1.onestep", "p2.fig9", "p1.fig16"]
    exps = {e.id: e for e in map(_exp, names)}
    ids = [e.id for e in select_experiments(exps, None)]
    assert ids == [
        "p1.onestep",
        "p1.fig7",
        "p1.fig16",
        "p2.fig9",
        "p2.fig10",
        "p2.table1",
        "p3.fig4",
    ]
    assert [e.id for e in select_experiments(exps, "p1")] == ["p1.onestep", "p1.fig7", "p1.fig16"]
    assert [e.id for e in select_experiments(exps, ["p3", "p2.fig10"])] == ["p2.fig10", "p3.fig4"]
    assert [e.id for e in select_experiments(exps, "p2.fig10, p1.fig7")] == ["p1.fig7", "p2.fig10"]
    allowed = "a paper or a registered experiment id: p1, p2, p3, p1.fig16, p1.fig7, p1.onestep"
    with pytest.raises(ConfigError, match=rf"^reproduce: only 'p2.fig99'; allowed: {allowed}, "):
        select_experiments(exps, "p2.fig99")


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"scale": "huge"}, "reproduce: scale 'huge'; allowed: one of ('tiny', 'quick', 'paper')"),
        ({"seed": -1}, "reproduce: seed -1; allowed: an integer >= 0"),
        ({"seed": 1.5}, "reproduce: seed 1.5; allowed: an integer >= 0"),
        ({"seed": False}, "reproduce: seed False; allowed: an integer >= 0"),
        ({"workers": -1}, "reproduce: workers -1; allowed: None (one per core) or an integer >= 0"),
        ({"workers": 1.5}, "reproduce: workers 1.5; allowed: None (one per core) or an integer "),
        ({"rerun": "yes"}, "reproduce: rerun 'yes'; allowed: True or False"),
        ({"progress": 0}, "reproduce: progress 0; allowed: None, True or False"),
        ({"only": 3}, "reproduce: only 3; allowed: None, or paper and experiment ids (a str or "),
        ({"only": ["p1", 2]}, "reproduce: only ['p1', 2]; allowed: None, or paper and experiment"),
        (
            {"only": "p3"},
            "reproduce: only 'p3'; allowed: selectors of at least one registered experiment "
            "(registered: none)",
        ),
    ],
)
def test_bad_options(tmp_path, registry, kwargs, message):
    with pytest.raises(ConfigError) as info:
        _run(tmp_path / "run", **kwargs)
    assert str(info.value).startswith(message)
    assert not (tmp_path / "run").exists()  # refused before anything is written


def test_full_run_without_any_experiment_writes_an_empty_report(tmp_path, registry):
    outcome = _run(tmp_path / "run")
    assert outcome.ok and outcome.results["experiments"] == {}
    assert outcome.results["summary"]["experiments"] == 0
    assert "## Timings" in outcome.report_md.read_text()


# ---------------------------------------------------------------------------------- schema


def test_results_json_matches_the_schema(tmp_path, toy):
    register_toy(toy)
    register(Experiment("p1.boom", "p1", "Boom", boom))
    doc = json.loads(_run(tmp_path / "run").results_path.read_text())
    assert validate(doc, RESULTS_SCHEMA) == []
    assert doc["scale"] == "tiny" and doc["seed"] == 0 and doc["version"]
    assert set(doc["seconds"]) == {"total", "discover", "stages", "experiments", "report"}
    target = doc["experiments"]["p3.toy"]["targets"][0]
    assert target == {
        "target": "w > 0",
        "measured": 5.0,
        "paper": 1.0,
        "meets_target": True,
        "kind": "reproduction",
        "basis": "project",
        "caveat": "",
    }


def test_the_tally_counts_reproduction_targets_only(tmp_path, registry, capsys):
    from anticipation.experiments.base import Target

    def mixed(exp_id):
        return lambda ctx: ExperimentResult(
            exp_id,
            "mixed",
            targets=[
                Target("a paper's result", 1, False),
                Target("batched equals depth-first", True, True, kind="software"),
                Target("another software check", False, False, kind="software"),
            ],
        )

    register(Experiment("p1.mixed", "p1", "mixed", mixed("p1.mixed")))
    register(Experiment("p2.extra.variant", "p2", "an unlisted id", mixed("p2.extra.variant")))
    out = tmp_path / "run"
    doc = json.loads(_run(out).results_path.read_text())
    assert validate(doc, RESULTS_SCHEMA) == []
    assert doc["summary"] == {
        "experiments": 2,
        "ok": 2,
        "failed": 0,
        "targets": 2,
        "met": 0,
        "missed": 2,
        "software_checks": 4,
        "software_checks_met": 2,
    }
    kinds = [t["kind"] for t in doc["experiments"]["p1.mixed"]["targets"]]
    assert kinds == ["reproduction", "software", "software"]
    md = (out / "report.md").read_text()
    assert "0 of 2 met, 2 missed (software checks, not counted: 2 of 4 passed)" in md
    assert "[software check] batched equals depth-first" in md
    assert "| `p1.mixed` | mixed | 0/1 met; software checks 1/2 passed |" in md
    # a stored target without ``kind`` (older results) reads back as a reproduction target
    assert Target.from_json({"target": "x", "meets_target": True}).kind == "reproduction"


@pytest.fixture(scope="module")
def valid_document(tmp_path_factory):
    """A results.json document from a real (toy) run, for mutation tests."""
    out = tmp_path_factory.mktemp("schema")

    def ok(ctx):
        from anticipation.experiments.base import Target

        return ExperimentResult("p2.ok", "ok", values={"x": 1}, targets=[Target("x", 1, True)])

    outcome = reproduce(
        out,
        scale="tiny",
        workers=1,
        progress=False,
        experiments={"p2.ok": Experiment("p2.ok", "p2", "ok", ok)},
    )
    return json.loads(outcome.results_path.read_text())


@pytest.mark.parametrize(
    ("path", "bad", "message"),
    [
        (("scale",), "huge", "$.scale: 'huge' is not one of"),
        (("seed",), True, "$.seed: expected integer, got boolean True"),
        (("seed",), -1, "$.seed: -1 is below the minimum 0"),
        (("seconds", "total"), "1 s", "$.seconds.total: expected number"),
        (("machine", "cpu_count"), 0, "$.machine.cpu_count: 0 is below the minimum 1"),
        (("experiments", "p2.ok", "status"), "done", "$.experiments['p2.ok'].status"),
        (
            ("experiments", "p2.ok", "targets", 0, "meets_target"),
            "yes",
            "$.experiments['p2.ok'].targets[0].meets_target: expected boolean, got string",
        ),
        (("experiments", "p2.ok", "figures"), [{"path": "/abs.png", "caption": ""}], "pattern"),
        (("started_utc",), "yesterday", "does not match the pattern"),
    ],
)
def test_schema_rejects_wrong_fields(valid_document, path, bad, message):
    doc = copy.deepcopy(valid_document)
    node = doc
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = bad
    errors = validate(doc, RESULTS_SCHEMA)
    assert any(message in e for e in errors), errors
    with pytest.raises(ExperimentError, match="results.json does not match the results.json"):
        check_results(doc)


def test_schema_rejects_missing_and_unexpected_fields(valid_document):
    doc = copy.deepcopy(valid_document)
    del doc["experiments"]["p2.ok"]["values"]
    doc["extra"] = 1
    doc["experiments"]["p9.bad"] = doc["experiments"]["p2.ok"]
    errors = validate(doc, RESULTS_SCHEMA)
    assert "$: unexpected field 'extra'" in errors
    assert "$.experiments['p2.ok']: the required field 'values' is missing" in errors
    assert any(e.startswith("$.experiments['p9.bad'] (name)") for e in errors)


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=20,
)


@settings(max_examples=40, deadline=None)
@given(values=st.dictionaries(st.text(max_size=8), json_values, max_size=5), measured=json_values)
def test_schema_accepts_any_json_values_and_measurements(valid_document, values, measured):
    doc = copy.deepcopy(valid_document)
    entry = doc["experiments"]["p2.ok"]
    entry["values"] = values
    entry["paper"] = values
    entry["targets"][0]["measured"] = measured
    assert validate(doc, RESULTS_SCHEMA) == []


def test_validator_refuses_keywords_it_does_not_implement():
    with pytest.raises(ValueError, match=r"schema keyword\(s\) \['oneOf'\]"):
        validate(1, {"oneOf": [{"type": "integer"}]})


def test_docs_describe_every_top_level_and_experiment_field():
    doc = (Path(__file__).parents[2] / "docs" / "results-json.md").read_text()
    fields = list(RESULTS_SCHEMA["properties"])
    fields += list(RESULTS_SCHEMA["$defs"]["experiment"]["properties"])
    fields += list(RESULTS_SCHEMA["$defs"]["target"]["properties"])
    missing = [f for f in fields if f"`{f}`" not in doc]
    assert not missing, f"docs/results-json.md does not describe {missing}"
    example = doc.split("```json\n", 1)[1].split("```", 1)[0]
    assert validate(json.loads(example), RESULTS_SCHEMA) == []  # the example is valid
