"""The loop behind ``anticipation reproduce``: every experiment, cached, timed, reported.

One run (:func:`reproduce`) discovers the experiment modules (``experiments/p1/fig7.py``, ...),
keeps those ``only`` selects, opens one executor (:mod:`~anticipation.experiments.sweep`) and
runs each experiment with a :class:`~anticipation.experiments.context.RunContext`
(:mod:`~anticipation.experiments.driver.runner`): one after the other in this process when the
executor runs one task at a time, else as tasks on the executor beside the training stages they
declare (:mod:`~anticipation.experiments.driver.schedule`). Then it writes ``OUT/results.json``
and then ``OUT/report.html`` and ``OUT/report.md`` (:mod:`~anticipation.experiments.driver.outputs`,
:mod:`~anticipation.experiments.driver.report`): results first, so that a failed write (a full
disk) never leaves a report describing a missing or older ``results.json``.

Caching and resuming work on two levels:

* **stages**: ``ctx.artifact(stage, params, build)`` keys a directory by the stage name, its
  parameters (which name the upstream artifacts they use), the seed, the scale and the library
  version. A changed parameter gives a new key, so exactly the stages that depend on it are
  rebuilt; an interrupted build leaves only a temporary directory that is removed, and the next
  run builds that stage again.
* **experiment results**: a finished experiment's result is stored and reused while the code it
  imports and its figure files are unchanged
  (:mod:`~anticipation.experiments.driver.result_cache`,
  :mod:`~anticipation.experiments.driver.fingerprint`). ``rerun=True`` ignores stored results.

An experiment that raises is recorded as failed (error and traceback in ``results.json`` and
the report) and the run goes on; the caller (the CLI) exits non-zero when any failed. Ctrl-C
stops the run; every file is written atomically, so nothing half-written is left behind, and
the next run continues from the last completed stage.

The names of the modules this one is built from (``select_experiments``, ``code_fingerprint``,
``machine_info``, ``RESULTS_FILE``, ``ReproduceOutcome``, ...) are importable from here too.
"""

from __future__ import annotations

import datetime as _dt
import importlib
import numbers
import time
import traceback
from collections.abc import Iterable, Mapping
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

from tqdm.auto import tqdm

from anticipation.experiments import experiment_modules
from anticipation.experiments.base import Experiment, registered
from anticipation.experiments.context import check_flag, check_scale, check_seed, config_error
from anticipation.experiments.driver.fingerprint import code_fingerprint
from anticipation.experiments.driver.outputs import (
    REPORT_FILES,
    RESULTS_FILE,
    ReproduceOutcome,
    logger,
    machine_info,
    results_document,
    summary_line,
    write_outputs,
)
from anticipation.experiments.driver.runner import TrackedContext, run_one
from anticipation.experiments.driver.schedule import run_scheduled
from anticipation.experiments.driver.schema import check_results
from anticipation.experiments.driver.selection import (
    PAPERS,
    parse_only,
    report_order,
    select_experiments,
    selected_papers,
)
from anticipation.experiments.sweep import (
    describe_executor,
    executor_slots,
    open_executor,
    scheduler_address,
)

__all__ = [
    "PAPERS",
    "REPORT_FILES",
    "RESULTS_FILE",
    "ReproduceOutcome",
    "TrackedContext",
    "code_fingerprint",
    "discover",
    "machine_info",
    "report_order",
    "reproduce",
    "scheduler_address",
    "select_experiments",
]

_WHERE = "reproduce"
"""The ``<where>`` of this module's :class:`~anticipation.errors.ConfigError` messages."""


def discover(only_papers: Iterable[str] = PAPERS) -> tuple[dict[str, Experiment], list[dict]]:
    """Import every experiment module; return the registry and the modules that failed.

    A module that raises on import (a syntax error, a missing dependency) does not stop the
    run: it is returned as ``{"module", "error", "traceback"}`` when its paper is in
    ``only_papers`` and counts as a failure. The modules come from this module's
    ``experiment_modules`` (tests replace it to discover nothing).
    """
    errors = []
    papers = tuple(only_papers)
    for name in experiment_modules():
        try:
            importlib.import_module(f"anticipation.experiments.{name}")
        except Exception as exc:
            if name.split(".")[0] in papers or name.startswith("act."):
                errors.append(
                    {
                        "module": f"anticipation.experiments.{name}",
                        "error": f"{type(exc).__name__}: {exc}",
                        "traceback": traceback.format_exc(),
                    }
                )
    return registered(), errors


def _check_workers(workers: Any) -> None:
    if workers is None:
        return
    if isinstance(workers, bool) or not isinstance(workers, numbers.Integral) or workers < 0:
        raise config_error(_WHERE, "workers", workers, "None (one per core) or an integer >= 0")


def reproduce(
    out_dir: str | Path = "reproduction",
    *,
    scale: str = "quick",
    seed: int = 0,
    only: Iterable[str] | str | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    executor: Executor | None = None,
    rerun: bool = False,
    progress: bool | None = None,
    experiments: Mapping[str, Experiment] | None = None,
) -> ReproduceOutcome:
    """Run the selected experiments and write ``results.json``, ``report.html``, ``report.md``.

    Args:
        out_dir: output directory (created); the cache lives in ``out_dir / "cache"``.
        scale: ``"tiny"`` (the end-to-end test, seconds), ``"quick"`` (the default: every
            experiment with smaller data and fewer runs) or ``"paper"`` (the papers' sizes).
        seed: the run's seed (an int ≥ 0); every random choice of every experiment derives
            from it.
        only: paper ids and/or experiment ids to run (default: all).
        workers: local worker processes for independent runs (``None``: one per core; 0 or 1:
            in this process). Ignored when ``executor`` is given.
        scheduler: a Dask scheduler address ``tcp://HOST:PORT`` (or ``HOST:PORT``, as Dask
            takes it: :func:`scheduler_address`) instead of local workers.
        executor: an already open executor to use (the caller shuts it down).
        rerun: ignore stored experiment results (stages stay cached).
        progress: tqdm bars and log lines: ``None`` on a terminal only, ``False`` never,
            ``True`` always.
        experiments: id -> experiment to choose from (default: discover the experiment
            modules of this package).

    Returns:
        The outcome; ``outcome.failed`` lists what raised.

    Raises:
        ConfigError: a bad scale, seed, selector, flag or executor option, as
            ``reproduce: <field> <value>; allowed: <range>``.
        KeyboardInterrupt: on Ctrl-C (completed stages stay cached, no partial files).
    """
    check_scale(_WHERE, scale)
    seed = check_seed(_WHERE, seed)
    _check_workers(workers)
    check_flag(_WHERE, "rerun", rerun)
    check_flag(_WHERE, "progress", progress, optional=True)
    if scheduler is not None:
        scheduler = scheduler_address(scheduler)
    out_dir = Path(out_dir)
    started = _dt.datetime.now(_dt.timezone.utc)
    t_start = time.perf_counter()
    selectors = parse_only(only)
    if experiments is None:
        experiments, import_errors = discover(selected_papers(selectors))
    else:
        import_errors = []
    selected = select_experiments(experiments, selectors)
    if selectors is not None and not selected and not import_errors:
        registered_ids = ", ".join(sorted(experiments)) or "none"
        raise config_error(
            _WHERE,
            "only",
            ",".join(selectors),
            f"selectors of at least one registered experiment (registered: {registered_ids})",
        )
    t_discover = time.perf_counter() - t_start
    out_dir.mkdir(parents=True, exist_ok=True)

    log = logger(progress)
    for error in import_errors:
        log(f"FAILED to import {error['module']}: {error['error']}")
    entries: dict[str, dict[str, Any]] = {}
    with _maybe_executor(executor, workers, scheduler) as ex:
        executor_line = describe_executor(ex)
        disable = None if progress is None else not progress
        if executor_slots(ex) > 1:  # stages and experiments side by side on the workers
            entries = run_scheduled(selected, out_dir, scale, seed, ex, rerun, progress, log)
        else:
            with tqdm(selected, desc="experiments", unit="exp", disable=disable) as bar:
                for experiment in bar:
                    bar.set_postfix_str(experiment.id)
                    entry = run_one(experiment, out_dir, scale, seed, ex, rerun, progress, bar)
                    entries[experiment.id] = entry
                    log(summary_line(experiment.id, entry))

    results = results_document(
        scale=scale,
        seed=seed,
        executor_line=executor_line,
        started_utc=started.isoformat(timespec="seconds"),
        only=selectors,
        discover_seconds=t_discover,
        entries=entries,
        import_errors=import_errors,
    )
    from anticipation.experiments.driver.report import render_html, render_markdown, write_report

    t_report = time.perf_counter()
    render_html(results), render_markdown(results)  # timed once, then written with the times
    results["seconds"]["report"] = round(time.perf_counter() - t_report, 3)
    results["seconds"]["total"] = round(time.perf_counter() - t_start, 3)
    check_results(results, source=str(out_dir / RESULTS_FILE))
    results_path, html_path, md_path = write_outputs(results, out_dir, write_report)
    failed = [i for i, e in entries.items() if e["status"] == "failed"]
    failed += [f"import:{e['module']}" for e in import_errors]
    return ReproduceOutcome(results, results_path, html_path, md_path, failed)


class _maybe_executor:
    """Use the caller's executor as is, or open (and later close) one from the options."""

    def __init__(self, executor: Executor | None, workers: int | None, scheduler: str | None):
        self._given = executor
        self._cm = None if executor is not None else open_executor(workers, scheduler)

    def __enter__(self) -> Executor:
        return self._given if self._cm is None else self._cm.__enter__()

    def __exit__(self, *exc: Any) -> bool | None:
        return None if self._cm is None else self._cm.__exit__(*exc)
