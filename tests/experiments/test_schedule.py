"""``reproduce`` with several workers: declared stages built once and ahead, results unchanged.

The toy experiments below are module-level (process-pool workers import this module by name).
Each asks the pipeline function :func:`model_stage` for its model; three of them declare it
(``Experiment.stages``), one does not, one cannot be pickled (it must run in the driver's
process), one declares a stage that fails.
"""

from __future__ import annotations

import functools
import json
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from anticipation.experiments.base import Experiment, ExperimentResult, RunContext, StageTask
from anticipation.experiments.driver.reproduce import reproduce
from anticipation.experiments.stage_tasks import closure
from anticipation.experiments.sweep import InProcessExecutor, LocalProcessPool, executor_slots

# ------------------------------------------------------------------- a toy pipeline


def _log(ctx: RunContext, what: str) -> None:
    with open(ctx.out_dir / "builds.log", "a") as f:
        f.write(f"{what}\n")


def data_stage(ctx: RunContext) -> Path:
    def build(tmp: Path) -> None:
        _log(ctx, "data")
        np.save(tmp / "x.npy", np.arange(5.0))

    return ctx.artifact("toy-data", {"v": 1}, build) / "x.npy"


def model_stage(ctx: RunContext, lr: int) -> Path:
    x_path = data_stage(ctx)

    def build(tmp: Path) -> None:
        _log(ctx, f"model{lr}")
        if lr < 0:
            raise ValueError(f"toy model: lr {lr} < 0")
        (tmp / "w.json").write_text(json.dumps({"w": float(lr * np.load(x_path).sum())}))

    return ctx.artifact("toy-model", {"data": x_path.parent, "lr": lr}, build) / "w.json"


DATA = StageTask(data_stage)


def declare(ctx: RunContext, lr: int) -> list[StageTask]:
    return [StageTask(model_stage, (lr,), after=(DATA,))]


def _noisy(x: float, seed: int) -> float:
    return float(x * x + np.random.default_rng(seed).normal())


def toy_run(ctx: RunContext, lr: int) -> ExperimentResult:
    w = json.loads(model_stage(ctx, lr).read_text())["w"]
    noisy = ctx.map(_noisy, [1.0, 2.0], [ctx.seed_for("toy", lr, i) for i in range(2)])
    return ExperimentResult(
        id=f"p3.toy{abs(lr)}", title="toy", values={"w": w, "noisy": noisy, "pid": os.getpid()}
    )


def toy(lr: int, declared: bool = True) -> Experiment:
    run = functools.partial(toy_run, lr=lr)
    stages = functools.partial(declare, lr=lr) if declared else None
    return Experiment(f"p3.toy{abs(lr)}", "p3", f"toy {lr}", run, stages)


def toys() -> dict[str, Experiment]:
    out = [toy(1), toy(2), toy(3, declared=False), toy(-9)]
    out.append(Experiment("p3.toy4", "p3", "toy 4", lambda ctx: toy_run(ctx, 4)))  # no pickle
    return {e.id: e for e in out}


def _run(out: Path, workers: int):
    return reproduce(out, scale="tiny", workers=workers, progress=False, experiments=toys())


def builds(out: Path) -> list[str]:
    return (out / "builds.log").read_text().split()


# -------------------------------------------------------------------------------- tests


def test_several_workers_build_each_stage_once_and_give_the_same_results(tmp_path):
    serial = _run(tmp_path / "serial", workers=1).results["experiments"]
    outcome = _run(tmp_path / "pool", workers=2)
    pool = outcome.results["experiments"]
    assert list(pool) == list(serial)  # report order, whoever finished first
    assert outcome.failed == ["p3.toy9"]
    assert "toy model: lr -9 < 0" in pool["p3.toy9"]["error"]  # the experiment's own retry
    for exp_id in ("p3.toy1", "p3.toy2", "p3.toy3", "p3.toy4"):
        got, want = pool[exp_id]["values"], serial[exp_id]["values"]
        assert {k: got[k] for k in ("w", "noisy")} == {k: want[k] for k in ("w", "noisy")}
    assert pool["p3.toy1"]["values"]["pid"] != os.getpid()  # ran on a worker
    assert pool["p3.toy4"]["values"]["pid"] == os.getpid()  # not picklable: here
    log = builds(tmp_path / "pool")
    assert sorted(log) == ["data", "model-9", "model-9", "model1", "model2", "model3", "model4"]
    ahead = [s for s in pool["p3.toy1"]["stages"] if s.get("ahead")]
    assert {s["stage"] for s in ahead if not s["cached"]} == {"toy-data", "toy-model"}
    own = [s for s in pool["p3.toy1"]["stages"] if not s.get("ahead")]
    assert own and all(s["cached"] for s in own)  # built ahead: the experiment found them
    assert not any(s.get("ahead") for s in pool["p3.toy3"]["stages"])  # declared nothing
    assert set(outcome.results["seconds"]["stages"]) == {"toy-data", "toy-model"}


def test_second_run_with_workers_reuses_every_result_in_this_process(tmp_path):
    _run(tmp_path, workers=2)
    before = builds(tmp_path)
    again = _run(tmp_path, workers=2).results["experiments"]
    assert all(e["cached"] for i, e in again.items() if i != "p3.toy9")
    assert builds(tmp_path) == before + ["model-9", "model-9"]  # only the failure retries


def test_on_a_dask_cluster_stages_go_to_the_cluster_and_experiments_stay_here(tmp_path):
    import torch

    distributed = pytest.importorskip("distributed")
    threads = torch.get_num_threads()
    serial = _run(tmp_path / "serial", workers=1).results["experiments"]
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
    ) as cluster:
        out = tmp_path / "dask"
        outcome = reproduce(
            out,
            scale="tiny",
            scheduler=cluster.scheduler_address,
            progress=False,
            experiments=toys(),
        )
    torch.set_num_threads(threads)
    got = outcome.results["experiments"]
    assert list(got) == list(serial) and outcome.failed == ["p3.toy9"]
    for exp_id in ("p3.toy1", "p3.toy2", "p3.toy3", "p3.toy4"):
        assert got[exp_id]["values"]["w"] == serial[exp_id]["values"]["w"]
        assert got[exp_id]["values"]["noisy"] == serial[exp_id]["values"]["noisy"]
    assert sorted(builds(out)) == [
        "data",
        "model-9",
        "model-9",
        "model1",
        "model2",
        "model3",
        "model4",
    ]
    assert any(s.get("ahead") and not s["cached"] for s in got["p3.toy1"]["stages"])


def test_executor_slots():
    assert executor_slots(None) == 1
    assert executor_slots(InProcessExecutor()) == 1
    pool = LocalProcessPool(2)
    try:
        assert executor_slots(pool) == 2
    finally:
        pool.shutdown()


# ---------------------------------------------------------------------------- closure


def _stage(name: str, *after: StageTask) -> StageTask:
    return StageTask(data_stage, (name,), after=after)


def test_closure_lists_dependencies_first_and_each_task_once():
    a = _stage("a")
    b = _stage("b", a)
    c = _stage("c", a, b)
    assert closure([c, b, a, c]) == [a, b, c]
    assert c.label == "data_stage('c')"


@settings(max_examples=50, deadline=None)
@given(st.lists(st.lists(st.integers(0, 30), max_size=3), min_size=1, max_size=12))
def test_closure_of_any_graph_orders_every_task_after_its_dependencies(parents):
    tasks: list[StageTask] = []
    for i, ps in enumerate(parents):  # task i depends on earlier tasks only: a DAG
        tasks.append(_stage(str(i), *(tasks[p % i] for p in ps) if i else ()))
    order = closure(reversed(tasks))
    assert sorted(order, key=lambda t: int(t.args[0])) == tasks  # each once, none missing
    position = {t: k for k, t in enumerate(order)}
    assert all(position[d] < position[t] for t in order for d in t.after)


# ------------------------------------------------------------------------- interrupted

SLOW_STAGE = """
import time

from anticipation.experiments.base import Experiment, ExperimentResult, StageTask


def slow_stage(ctx):
    def build(tmp):
        (tmp / "half.bin").write_bytes(b"0" * 1000)
        (ctx.out_dir / "building").write_text("yes")
        time.sleep(120)

    return ctx.artifact("slow", {}, build)


def declared(ctx):
    return [StageTask(slow_stage)]


def run(ctx):
    slow_stage(ctx)
    return ExperimentResult("p1.slow", "slow")


EXPERIMENT = Experiment("p1.slow", "p1", "slow", run, declared)
"""

SLOW_RUN = """
import sys
sys.path.insert(0, sys.argv[2])
import slow_stage_module
from anticipation.experiments.base import register
from anticipation.experiments.driver import reproduce as rep

if __name__ == "__main__":  # spawned workers import this file again
    rep.experiment_modules = lambda: []
    register(slow_stage_module.EXPERIMENT)
    from anticipation.cli import main

    sys.exit(main(["reproduce", "--scale", "tiny", "--out", sys.argv[1], "--workers", "2"]))
"""


def test_sigterm_stops_a_stage_building_on_a_worker(tmp_path):
    """SIGTERM (a batch system's time limit) to ``reproduce --workers 2`` stops the workers too."""
    import signal
    import subprocess
    import sys
    import time

    module_dir = tmp_path / "mod"
    module_dir.mkdir()
    (module_dir / "slow_stage_module.py").write_text(SLOW_STAGE)
    script = tmp_path / "slow_run.py"
    script.write_text(SLOW_RUN)
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, str(script), str(out), str(module_dir)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        for _ in range(600):  # until the stage has started on a worker (at most a minute)
            if (out / "building").exists() or proc.poll() is not None:
                break
            time.sleep(0.1)
        assert (out / "building").exists(), proc.communicate(timeout=5)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)  # a hang guard: the stage sleeps 120 s
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "interrupted; the temporary files" in err
    assert not (out / "results.json").exists()
    assert not list((out / "cache").glob("slow-*/half.bin"))  # nothing half-built in place
