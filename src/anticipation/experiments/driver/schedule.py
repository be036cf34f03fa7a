"""Experiments and the stages they declare, on every worker at once (``reproduce --workers N``).

Run one after the other in the driver's process, the experiments leave all cores but one idle
while a model trains: at quick scale P1's Eq. 1 training alone took 221 of the run's 804 s on
one core of two (issue 17). With more than one worker (:func:`~anticipation.experiments.sweep.
executor_slots`), :func:`run_scheduled` sends the work to the executor as a small dependency
graph instead:

* every **stage** the selected experiments declare (``Experiment.stages``,
  :mod:`~anticipation.experiments.stage_tasks`) is one task, submitted once the stages it reads
  (:attr:`~anticipation.experiments.stage_tasks.StageTask.after`) are built;
* on a pool of local processes, every **experiment** is one task, submitted once its declared
  stages are built; inside it, ``ctx.map`` runs in the worker's own process (a worker cannot
  hand tasks to its pool). A Dask cluster's workers run several tasks as threads of one process
  and experiments draw figures (pyplot is not thread-safe), so there the experiments run in
  this process, one after the other, once the cluster has built every declared stage, their
  ``ctx.map`` tasks on the cluster as before.

At most as many tasks run as the executor has slots, stages first (they unblock the most), then
experiments in report order. Stored results are reused in this process before anything is sent.
What a stage task asked for is listed in the ``stages`` of the first experiment that declared
it, marked ``"ahead": true`` (so ``seconds.stages`` of ``results.json`` still sums every build
once), and that experiment's ``seconds`` no longer include it. Numbers do not change: every
stage's key and seed come from its parameters, and every task runs with the threads and device
environment of a ``ctx.map`` task.

A stage task that fails is logged and left to its experiments, which build it again and record
the error as their own failure; an experiment that cannot be pickled (a test's lambda) runs in
this process after the others, as on Dask; a full disk stops the run as it does in the
sequential loop.
"""

from __future__ import annotations

import pickle
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

from tqdm.auto import tqdm

from anticipation import device as _device
from anticipation.experiments.base import Experiment, RunContext
from anticipation.experiments.driver.outputs import summary_line
from anticipation.experiments.driver.runner import (
    TrackedContext,
    disk_full,
    failed_entry,
    run_one,
    stored_entry,
)
from anticipation.experiments.stage_tasks import StageTask, closure
from anticipation.experiments.sweep import (
    LocalProcessPool,
    _PinnedTask,
    executor_slots,
    task_threads,
)

__all__ = ["build_stage_task", "run_experiment_task", "run_scheduled"]


def build_stage_task(task: StageTask, out_dir: str, scale: str, seed: int) -> list[dict[str, Any]]:
    """Build one declared stage (a worker task); return the stage log of what it asked for."""
    ctx = TrackedContext(out_dir=Path(out_dir), scale=scale, seed=seed, progress=False)
    task.build(ctx, *task.args)
    return ctx.stage_log


def run_experiment_task(experiment: Experiment, out_dir: str, scale: str, seed: int) -> dict:
    """Run one experiment in a worker (its ``ctx.map`` in the same process); return its entry.

    The driver has already found no stored result to reuse, so the worker does not look again.
    """
    return run_one(experiment, Path(out_dir), scale, seed, None, True, False, None)


def _picklable(experiment: Experiment) -> bool:
    try:
        pickle.dumps(experiment, protocol=pickle.HIGHEST_PROTOCOL)
    except (pickle.PicklingError, TypeError, AttributeError):
        return False
    return True


class _Graph:
    """The stage and experiment nodes of a run and which of them are built, sent or done."""

    def __init__(
        self, declaring: Sequence[Experiment], sent: Sequence[Experiment], plan_ctx: RunContext
    ) -> None:
        """The stages ``declaring`` declare and the experiments ``sent`` to the executor."""
        self.needs = {
            e.id: closure(e.stages(plan_ctx)) if e.stages is not None else [] for e in declaring
        }
        self.stages = closure(t for e in declaring for t in self.needs[e.id])
        self.asker: dict[StageTask, str] = {}
        for e in declaring:
            for task in self.needs[e.id]:
                self.asker.setdefault(task, e.id)
        self.experiments = list(sent)
        self.built: set[StageTask] = set()
        self.sent: set[Any] = set()

    def ready(self) -> list[StageTask | Experiment]:
        """Nodes not yet sent whose inputs are built: stages first, then experiments."""
        stages = [
            t for t in self.stages if t not in self.sent and all(d in self.built for d in t.after)
        ]
        exps = [
            e
            for e in self.experiments
            if e.id not in self.sent and all(t in self.built for t in self.needs[e.id])
        ]
        return [*stages, *exps]


def run_scheduled(
    experiments: Sequence[Experiment],
    out_dir: Path,
    scale: str,
    seed: int,
    executor: Executor,
    rerun: bool,
    progress: bool | None,
    log: Callable[[str], None],
) -> dict[str, dict[str, Any]]:
    """Run ``experiments`` and their declared stages on ``executor``; return id -> entry.

    The entries come back in the order of ``experiments`` (see the module docstring for how
    the work is ordered and where the stage times go).
    """
    entries: dict[str, dict[str, Any]] = {}
    todo = []
    for e in experiments:
        entry = None if rerun else stored_entry(e, out_dir, scale, seed)
        if entry is None:
            todo.append(e)
        else:
            entries[e.id] = entry
            log(summary_line(e.id, entry))
    # experiments draw figures (pyplot is not thread-safe): only to one-task-per-process pools
    one_per_process = isinstance(executor, LocalProcessPool | ProcessPoolExecutor)
    remote = [e for e in todo if one_per_process and _picklable(e)]
    graph = _Graph(
        todo, remote, RunContext(out_dir=out_dir, scale=scale, seed=seed, progress=False)
    )
    built_logs: dict[str, list[dict[str, Any]]] = {e.id: [] for e in todo}
    slots = max(1, executor_slots(executor))
    args = (str(out_dir), scale, seed)
    disable = None if progress is None else not progress
    with tqdm(total=len(experiments), desc="experiments", unit="exp", disable=disable) as bar:
        bar.update(len(entries))
        in_flight: dict[Future, StageTask | Experiment] = {}
        while len(graph.sent) < len(graph.stages) + len(remote) or in_flight:
            for node in graph.ready()[: slots - len(in_flight)]:
                in_flight[_submit(executor, node, args)] = node
                graph.sent.add(node if isinstance(node, StageTask) else node.id)
            bar.set_postfix_str(", ".join(_name(n) for n in in_flight.values()))
            done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
            for future in done:
                node = in_flight.pop(future)
                if isinstance(node, StageTask):
                    built_logs[graph.asker[node]] += _stage_log(future, node, log)
                    graph.built.add(node)
                else:
                    entries[node.id] = _entry(future, node)
                    log(summary_line(node.id, entries[node.id]))
                    bar.update(1)
        for e in todo:
            if e.id not in entries:  # not sent: in this process, with the executor
                entries[e.id] = run_one(e, out_dir, scale, seed, executor, rerun, progress, bar)
                log(summary_line(e.id, entries[e.id]))
                bar.update(1)
    for exp_id, logs in built_logs.items():
        entries[exp_id]["stages"] = logs + entries[exp_id]["stages"]
    return {e.id: entries[e.id] for e in experiments}


def _submit(executor: Executor, node: StageTask | Experiment, args: tuple) -> Future:
    """Send one node with the threads and device environment of a ``ctx.map`` task."""
    task = build_stage_task if isinstance(node, StageTask) else run_experiment_task
    fn = _PinnedTask(task, task_threads(), False, _device.environment())
    return executor.submit(fn, node, *args)


def _name(node: StageTask | Experiment) -> str:
    return node.label if isinstance(node, StageTask) else node.id


def _stage_log(future: Future, task: StageTask, log: Callable[[str], None]) -> list[dict]:
    """The stage log of a finished stage task; a failure is logged and left to the experiment."""
    try:
        return [{**stage, "ahead": True} for stage in future.result()]
    except Exception as exc:
        if disk_full(exc):
            raise
        log(f"stage {task.label} failed ({type(exc).__name__}: {exc}); its experiments retry it")
        return []


def _entry(future: Future, experiment: Experiment) -> dict[str, Any]:
    """The entry of a finished experiment task (a lost worker becomes a failed entry, 0 s)."""
    try:
        return future.result()
    except Exception as exc:
        if disk_full(exc):
            raise
        return failed_entry(experiment, exc, 0.0, [])
