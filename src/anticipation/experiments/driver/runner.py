"""One experiment of a run: reuse its stored result or run it, and check what it returned.

:func:`run_one` gives each experiment a :class:`TrackedContext` (a
:class:`~anticipation.experiments.context.RunContext` that records what each stage cost),
reuses its stored result where :mod:`~anticipation.experiments.driver.result_cache` allows,
and otherwise runs it. An experiment that raises becomes a ``"failed"`` entry with its error
and traceback instead of stopping the run, except on a full disk (``ENOSPC``, ``EDQUOT``),
which stops the run before ``results.json`` and the reports are written (the stages completed
so far stay cached, so the rerun continues); a result that breaks the contract (not an
:class:`~anticipation.experiments.base.ExperimentResult`, another id, a figure that was not
written or lies outside the output directory, values that are not JSON-able) is such a failure
too, with a message that says what to fix.
"""

from __future__ import annotations

import errno
import json
import time
import traceback
from collections.abc import Callable
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

from anticipation.errors import ExperimentError
from anticipation.experiments.base import Experiment, ExperimentResult, RunContext, _clean
from anticipation.experiments.driver.result_cache import (
    load_stored,
    result_key,
    store_result,
    stored_path,
)

__all__ = [
    "TrackedContext",
    "disk_full",
    "failed_entry",
    "result_body",
    "run_one",
    "stored_entry",
]


class TrackedContext(RunContext):
    """A :class:`RunContext` that records what each stage cost.

    For each stage it is asked for: its key, whether it was cached, and how long its build
    took, exclusive of the stages built inside it. A stage that another process was building
    (its lock held) counts as cached once that build is done, with 0 s: the wait is the
    experiment's time, not a second build.
    """

    def __post_init__(self) -> None:
        super().__post_init__()
        self.stage_log: list[dict[str, Any]] = []
        self.on_stage: Callable[[str], None] | None = None
        self._nested: list[float] = []

    def artifact(self, stage: str, params: dict[str, Any], build: Callable[[Path], None]) -> Path:
        """As :meth:`RunContext.artifact`; logged in ``stage_log``, named by ``on_stage``."""
        key = self.artifact_key(stage, params)
        cached = self.is_cached(stage, params)
        if not cached and self.on_stage is not None:
            self.on_stage(stage)
        built: list[bool] = []

        def tracked_build(tmp: Path) -> None:
            built.append(True)
            build(tmp)

        start = time.perf_counter()
        self._nested.append(0.0)
        try:
            path = super().artifact(stage, params, tracked_build)
        finally:
            inner = self._nested.pop()
            elapsed = time.perf_counter() - start if built else 0.0
            if self._nested:
                self._nested[-1] += elapsed
        seconds = max(0.0, elapsed - inner)
        self.stage_log.append({"stage": stage, "key": key, "cached": not built, "seconds": seconds})
        return path


def run_one(
    experiment: Experiment,
    out_dir: Path,
    scale: str,
    seed: int,
    executor: Executor,
    rerun: bool,
    progress: bool | None,
    bar: Any,
) -> dict[str, Any]:
    """Run (or reuse) one experiment and return its ``results.json`` entry.

    Args:
        experiment: the experiment.
        out_dir: the run's output directory.
        scale: the run's scale.
        seed: the run's seed.
        executor: where the experiment's independent runs go.
        rerun: ignore its stored result.
        progress: the run's progress setting (see ``RunContext.progress``).
        bar: the run's progress bar, whose postfix names the stage being built (``None``:
            no bar, as in a worker process).
    """
    ctx = TrackedContext(
        out_dir=out_dir, scale=scale, seed=seed, executor=executor, progress=progress
    )
    if bar is not None:
        ctx.on_stage = lambda stage: bar.set_postfix_str(f"{experiment.id}: {stage}")
    key = result_key(experiment, scale, seed)
    stored = stored_path(ctx.cache_dir, experiment.id, key)
    start = time.perf_counter()
    if not rerun:
        entry = _reused(stored, out_dir, start)
        if entry is not None:
            return entry
    try:
        result = experiment.run(ctx)
        body = result_body(experiment, result, out_dir)
    except Exception as exc:
        if disk_full(exc):
            raise  # the disk is full, not the experiment wrong: stop the run, write nothing
        return failed_entry(experiment, exc, time.perf_counter() - start, ctx.stage_log)
    seconds = time.perf_counter() - start
    entry = {
        **_entry_base(experiment),
        **body,
        "status": "ok",
        "seconds": seconds,
        "computed_seconds": seconds,
        "stages": ctx.stage_log,
    }
    store_result(stored, key, entry)
    return entry


def disk_full(exc: BaseException) -> bool:
    """Whether ``exc`` says the disk (or the user's quota) is full: the run must stop."""
    return isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT)


def _entry_base(experiment: Experiment) -> dict[str, Any]:
    return {
        "paper_id": experiment.paper,
        "title": experiment.title,
        "cached": False,
        "error": None,
        "traceback": None,
    }


def failed_entry(
    experiment: Experiment, exc: BaseException, seconds: float, stages: list[dict[str, Any]]
) -> dict[str, Any]:
    """The ``results.json`` entry of an experiment that raised ``exc`` after ``seconds``."""
    return {
        **_entry_base(experiment),
        **ExperimentResult(experiment.id, experiment.title).to_json(),
        "title": experiment.title,
        "status": "failed",
        "error": f"{type(exc).__name__}: {exc}",
        "traceback": "".join(traceback.format_exception(exc)),
        "seconds": seconds,
        "computed_seconds": seconds,
        "stages": stages,
    }


def stored_entry(
    experiment: Experiment, out_dir: Path, scale: str, seed: int
) -> dict[str, Any] | None:
    """The experiment's stored ``results.json`` entry if it may be reused, else ``None``."""
    start = time.perf_counter()
    cache_dir = RunContext(out_dir=out_dir, scale=scale, seed=seed).cache_dir
    stored = stored_path(cache_dir, experiment.id, result_key(experiment, scale, seed))
    return _reused(stored, out_dir, start)


def _reused(stored: Path, out_dir: Path, start: float) -> dict[str, Any] | None:
    """The entry stored at ``stored`` if valid (marked cached, timed from ``start``)."""
    reused = load_stored(stored, out_dir)
    if reused is None:
        return None
    entry = reused["entry"]
    entry.update(cached=True, seconds=time.perf_counter() - start)
    return entry


def result_body(experiment: Experiment, result: Any, out_dir: Path) -> dict[str, Any]:
    """Check what ``run`` returned and turn it into the JSON form of ``results.json``.

    Raises:
        ExperimentError: ``result`` is not an ``ExperimentResult`` of ``experiment``'s id, a
            figure is missing or outside ``out_dir``, or a value is not JSON-able.
    """
    if not isinstance(result, ExperimentResult):
        raise ExperimentError(
            f"{experiment.id}: run() returned {type(result).__name__}; it must return an "
            "anticipation.experiments.base.ExperimentResult"
        )
    if result.id != experiment.id:
        raise ExperimentError(
            f"{experiment.id}: run() returned a result with id {result.id!r}; it must be "
            f"the registered id {experiment.id!r}"
        )
    body = result.to_json()
    for figure in body["figures"]:
        path = Path(figure["path"])
        if path.is_absolute():
            try:
                path = path.resolve().relative_to(out_dir.resolve())
            except ValueError:
                raise ExperimentError(
                    f"{experiment.id}: figure {figure['path']!r} is outside the output "
                    f"directory {str(out_dir)!r}; write figures with ctx.figure_path(name)"
                ) from None
            figure["path"] = path.as_posix()
        if not (out_dir / path).is_file():
            raise ExperimentError(
                f"{experiment.id}: figure file {figure['path']!r} was not written "
                f"(expected under {str(out_dir)!r})"
            )
    try:
        text = json.dumps(body, allow_nan=False, default=_json_default)
    except (TypeError, ValueError) as exc:
        raise ExperimentError(
            f"{experiment.id}: the result is not JSON-able ({exc}); values, paper, tables and "
            "targets' measured values must be numbers, strings, lists or dicts"
        ) from exc
    return json.loads(text)


def _json_default(value: Any) -> Any:
    if isinstance(value, Path):
        return str(value)
    cleaned = _clean(value)
    if cleaned is not value:
        return cleaned
    raise TypeError(f"{type(value).__name__} {value!r:.60} is not JSON-able")
