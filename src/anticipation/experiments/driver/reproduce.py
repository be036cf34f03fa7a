"""The loop behind ``anticipation reproduce``: every experiment, cached, timed, reported.

One run (:func:`reproduce`) discovers the experiment modules (``experiments/p1_*.py``, ...),
keeps those ``only`` selects, opens one executor (:mod:`~anticipation.experiments.sweep`) and
runs each experiment with a :class:`~anticipation.experiments.base.RunContext`. Every stage an
experiment builds (data collection, training, evaluation sweeps) goes through
``ctx.artifact``, which caches it by content under ``OUT/cache``. Then it writes
``OUT/results.json`` (:mod:`~anticipation.experiments.driver.schema`, ``docs/results-json.md``)
and then ``OUT/report.html`` and ``OUT/report.md`` (:mod:`~anticipation.experiments.driver.report`):
results first, so that a failed write (a full disk) never leaves a report describing a
missing or older ``results.json``.

Caching and resuming work on two levels:

* **stages**: ``ctx.artifact(stage, params, build)`` keys a directory by the stage name, its
  parameters (which name the upstream artifacts they use), the seed, the scale and the library
  version. A changed parameter gives a new key, so exactly the stages that depend on it are
  rebuilt; an interrupted build leaves only a temporary directory that is removed, and the next
  run builds that stage again.
* **experiment results**: a finished experiment's result is stored under
  ``OUT/cache/results/ID-KEY.json``, where the key covers the id, scale, seed, version and a
  fingerprint of the source of the experiment's module and of every ``anticipation`` module it
  imports (transitively). A second run reuses it while the code and the figure files are
  unchanged; editing a module that the experiment uses reruns it (its stages stay cached unless
  their parameters changed). ``rerun=True`` ignores stored results.

An experiment that raises is recorded as failed (error and traceback in ``results.json`` and
the report) and the run goes on; the caller (the CLI) exits non-zero when any failed. Ctrl-C
stops the run; every file is written atomically, so nothing half-written is left behind, and
the next run continues from the last completed stage.
"""

from __future__ import annotations

import ast
import datetime as _dt
import functools
import hashlib
import importlib
import json
import platform
import re
import sys
import time
import traceback
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import Executor
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

from tqdm.auto import tqdm

import anticipation
from anticipation import __version__
from anticipation._atomic import write_text_atomic
from anticipation.errors import ConfigError, ExperimentError
from anticipation.experiments import experiment_modules
from anticipation.experiments.base import (
    Experiment,
    ExperimentResult,
    RunContext,
    _clean,
    registered,
    stable_hash,
)
from anticipation.experiments.driver.report import is_reproduction, targets_status
from anticipation.experiments.driver.schema import FORMAT_VERSION, check_results
from anticipation.experiments.sweep import (
    describe_executor,
    open_executor,
    scheduler_address,
    usable_cpus,
)
from anticipation.scales import SCALES

__all__ = [
    "PAPERS",
    "ReproduceOutcome",
    "report_order",
    "reproduce",
    "select_experiments",
]

PAPERS = ("p1", "p2", "p3")
"""Paper ids, in report order."""

RESULTS_FILE = "results.json"
REPORT_FILES = ("report.html", "report.md")


@dataclass
class ReproduceOutcome:
    """What :func:`reproduce` produced.

    Attributes:
        results: the ``results.json`` document.
        results_path: ``OUT/results.json``.
        report_html: ``OUT/report.html``.
        report_md: ``OUT/report.md``.
        failed: ids of the experiments that raised, plus ``"import:MODULE"`` for experiment
            modules that could not be imported.
    """

    results: dict[str, Any]
    results_path: Path
    report_html: Path
    report_md: Path
    failed: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True when every selected experiment ran (targets may still be missed)."""
        return not self.failed


class _TrackedContext(RunContext):
    """A :class:`RunContext` that records what each stage cost.

    For each stage it is asked for: its key, whether it was cached, and how long its build
    took, exclusive of the stages built inside it.
    """

    def __post_init__(self) -> None:
        super().__post_init__()
        self.stage_log: list[dict[str, Any]] = []
        self.on_stage: Callable[[str], None] | None = None
        self._nested: list[float] = []

    def artifact(self, stage: str, params: dict[str, Any], build: Callable[[Path], None]) -> Path:
        key = self.artifact_key(stage, params)
        cached = self.is_cached(stage, params)
        if not cached and self.on_stage is not None:
            self.on_stage(stage)
        start = time.perf_counter()
        self._nested.append(0.0)
        try:
            path = super().artifact(stage, params, build)
        finally:
            inner = self._nested.pop()
            elapsed = time.perf_counter() - start
            if self._nested:
                self._nested[-1] += elapsed
        self.stage_log.append(
            {"stage": stage, "key": key, "cached": cached, "seconds": max(0.0, elapsed - inner)}
        )
        return path


def discover(only_papers: Iterable[str] = PAPERS) -> tuple[dict[str, Experiment], list[dict]]:
    """Import every experiment module; return the registry and the modules that failed.

    A module that raises on import (a syntax error, a missing dependency) does not stop the
    run: it is returned as ``{"module", "error", "traceback"}`` when its paper is in
    ``only_papers`` and counts as a failure.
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


def select_experiments(
    experiments: Mapping[str, Experiment], only: Iterable[str] | str | None
) -> list[Experiment]:
    """The experiments ``only`` selects, in report order (see :func:`report_order`).

    Args:
        experiments: id -> experiment.
        only: ``None`` (all), or paper ids (``"p1"``) and experiment ids (``"p2.fig10"``), as a
            list or one comma-separated string.

    Raises:
        ConfigError: a selector that is neither a paper nor a registered experiment id.
    """
    ordered = sorted(experiments.values(), key=report_order)
    selectors = _parse_only(only)
    if selectors is None:
        return ordered
    for selector in selectors:
        if selector not in PAPERS and selector not in experiments:
            allowed = ", ".join([*PAPERS, *sorted(experiments)])
            raise ConfigError(
                f"--only {selector!r} is neither a paper nor a registered experiment; "
                f"allowed: {allowed}"
            )
    return [e for e in ordered if e.paper in selectors or e.id in selectors]


def report_order(experiment: Experiment) -> tuple:
    """Sort key of the report order.

    Paper (P1, P2, P3), then ids without a number first (``p1.onestep``), then by name with
    numbers read as numbers (``p2.fig9``, ``p2.fig10``, ``p2.table1``).
    """
    paper = PAPERS.index(experiment.paper) if experiment.paper in PAPERS else len(PAPERS)
    parts = [p for p in re.split(r"(\d+)", experiment.id.split(".", 1)[-1]) if p]
    natural = tuple((0, int(p), "") if p.isdigit() else (1, 0, p) for p in parts)
    return (paper, any(p.isdigit() for p in parts), natural)


def _parse_only(only: Iterable[str] | str | None) -> list[str] | None:
    if only is None:
        return None
    items = only.split(",") if isinstance(only, str) else [p for o in only for p in o.split(",")]
    selectors = [s.strip() for s in items if s.strip()]
    return selectors or None


def _papers_of(selectors: list[str] | None) -> tuple[str, ...]:
    if selectors is None:
        return PAPERS
    return tuple(sorted({s.split(".")[0] for s in selectors} & set(PAPERS)))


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
        scale: ``"tiny"`` (the end-to-end test, seconds), ``"quick"`` (default, ≤ 15 min on 2
            cores) or ``"paper"`` (the papers' sizes).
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
        ConfigError: a bad scale, seed, selector or executor option.
        KeyboardInterrupt: on Ctrl-C (completed stages stay cached, no partial files).
    """
    if scale not in SCALES:
        raise ConfigError(f"--scale must be one of {', '.join(SCALES)}; got {scale!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"--seed must be an integer >= 0; got {seed!r}")
    if scheduler is not None:
        scheduler = scheduler_address(scheduler)
    out_dir = Path(out_dir)
    started = _dt.datetime.now(_dt.timezone.utc)
    t_start = time.perf_counter()
    selectors = _parse_only(only)
    if experiments is None:
        experiments, import_errors = discover(_papers_of(selectors))
    else:
        import_errors = []
    selected = select_experiments(experiments, selectors)
    if selectors is not None and not selected and not import_errors:
        raise ConfigError(
            f"--only {','.join(selectors)!r} selects no registered experiment; "
            f"registered: {', '.join(sorted(experiments)) or 'none'}"
        )
    t_discover = time.perf_counter() - t_start
    out_dir.mkdir(parents=True, exist_ok=True)

    log = _logger(progress)
    for error in import_errors:
        log(f"FAILED to import {error['module']}: {error['error']}")
    entries: dict[str, dict[str, Any]] = {}
    stage_seconds: dict[str, float] = {}
    with _maybe_executor(executor, workers, scheduler) as ex:
        executor_line = describe_executor(ex)
        disable = None if progress is None else not progress
        with tqdm(selected, desc="experiments", unit="exp", disable=disable) as bar:
            for experiment in bar:
                bar.set_postfix_str(experiment.id)
                entry = _run_one(experiment, out_dir, scale, seed, ex, rerun, progress, bar)
                entries[experiment.id] = entry
                for stage in entry["stages"]:
                    name = stage["stage"]
                    stage_seconds[name] = stage_seconds.get(name, 0.0) + stage["seconds"]
                log(_summary_line(experiment.id, entry))

    results = {
        "format_version": FORMAT_VERSION,
        "scale": scale,
        "seed": seed,
        "version": __version__,
        "machine": machine_info(executor_line),
        "started_utc": started.isoformat(timespec="seconds"),
        "only": selectors,
        "seconds": {
            "total": 0.0,
            "discover": round(t_discover, 3),
            "stages": {k: round(v, 3) for k, v in stage_seconds.items()},
            "experiments": {k: round(e["seconds"], 3) for k, e in entries.items()},
            "report": 0.0,
        },
        "summary": _summary(entries),
        "import_errors": import_errors,
        "experiments": entries,
    }
    from anticipation.experiments.driver.report import render_html, render_markdown, write_report

    t_report = time.perf_counter()
    render_html(results), render_markdown(results)  # timed once, then written with the times
    results["seconds"]["report"] = round(time.perf_counter() - t_report, 3)
    results["seconds"]["total"] = round(time.perf_counter() - t_start, 3)
    check_results(results, source=str(out_dir / RESULTS_FILE))
    results_path, html_path, md_path = _write_outputs(results, out_dir, write_report)
    failed = [i for i, e in entries.items() if e["status"] == "failed"]
    failed += [f"import:{e['module']}" for e in import_errors]
    return ReproduceOutcome(results, results_path, html_path, md_path, failed)


def _write_outputs(
    results: dict[str, Any],
    out_dir: Path,
    write_report: Callable[[Mapping[str, Any], Path], tuple[Path, Path]],
) -> tuple[Path, Path, Path]:
    """Write ``results.json``, then the reports; return the three paths.

    The order keeps the outputs consistent when a write fails (a full disk, Ctrl-C): if
    ``results.json`` cannot be written, the previous run's results and reports stay as they
    were, matching each other; if a report cannot be written, the reports in ``out_dir``
    (older than the new ``results.json``) are removed, so no report ever describes other
    results than ``results.json`` (a rerun renders them again from the stored results; so
    does :func:`~anticipation.experiments.driver.report.render_from_results`).
    """
    results_path = write_text_atomic(
        out_dir / RESULTS_FILE, json.dumps(results, indent=2, allow_nan=False) + "\n"
    )
    try:
        html_path, md_path = write_report(results, out_dir)
    except BaseException:
        for name in REPORT_FILES:
            (out_dir / name).unlink(missing_ok=True)
        raise
    return results_path, html_path, md_path


class _maybe_executor:
    """Use the caller's executor as is, or open (and later close) one from the options."""

    def __init__(self, executor: Executor | None, workers: int | None, scheduler: str | None):
        self._given = executor
        self._cm = None if executor is not None else open_executor(workers, scheduler)

    def __enter__(self) -> Executor:
        return self._given if self._cm is None else self._cm.__enter__()

    def __exit__(self, *exc: Any) -> bool | None:
        return None if self._cm is None else self._cm.__exit__(*exc)


def _run_one(
    experiment: Experiment,
    out_dir: Path,
    scale: str,
    seed: int,
    executor: Executor,
    rerun: bool,
    progress: bool | None,
    bar: Any,
) -> dict[str, Any]:
    """Run (or reuse) one experiment and return its ``results.json`` entry."""
    ctx = _TrackedContext(
        out_dir=out_dir, scale=scale, seed=seed, executor=executor, progress=progress
    )
    ctx.on_stage = lambda stage: bar.set_postfix_str(f"{experiment.id}: {stage}")
    result_key = stable_hash(
        {
            "id": experiment.id,
            "scale": scale,
            "seed": seed,
            "version": __version__,
            "code": code_fingerprint(experiment.run),
        }
    )
    stored = ctx.cache_dir / "results" / f"{experiment.id}-{result_key}.json"
    start = time.perf_counter()
    if not rerun:
        reused = _load_stored(stored, out_dir)
        if reused is not None:
            entry = reused["entry"]
            entry.update(cached=True, seconds=time.perf_counter() - start)
            return entry
    base = {
        "paper_id": experiment.paper,
        "title": experiment.title,
        "cached": False,
        "error": None,
        "traceback": None,
    }
    try:
        result = experiment.run(ctx)
        body = _result_body(experiment, result, out_dir)
    except Exception as exc:
        seconds = time.perf_counter() - start
        return {
            **base,
            **ExperimentResult(experiment.id, experiment.title).to_json(),
            "title": experiment.title,
            "status": "failed",
            "error": f"{type(exc).__name__}: {exc}",
            "traceback": traceback.format_exc(),
            "seconds": seconds,
            "computed_seconds": seconds,
            "stages": ctx.stage_log,
        }
    seconds = time.perf_counter() - start
    entry = {
        **base,
        **body,
        "status": "ok",
        "seconds": seconds,
        "computed_seconds": seconds,
        "stages": ctx.stage_log,
    }
    stored_entry = {
        **entry,
        "stages": [{**s, "cached": True, "seconds": 0.0} for s in entry["stages"]],
    }
    write_text_atomic(
        stored, json.dumps({"key": result_key, "entry": stored_entry}, allow_nan=False)
    )
    return entry


def _result_body(experiment: Experiment, result: Any, out_dir: Path) -> dict[str, Any]:
    """Check what ``run`` returned and turn it into the JSON form of ``results.json``."""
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


def _load_stored(path: Path, out_dir: Path) -> dict[str, Any] | None:
    """A stored result whose figure files still exist, or ``None``."""
    try:
        stored = json.loads(path.read_text("utf-8"))
    except (OSError, ValueError):
        return None
    entry = stored.get("entry") if isinstance(stored, dict) else None
    if not isinstance(entry, dict) or entry.get("status") != "ok":
        return None
    if not all((out_dir / f["path"]).is_file() for f in entry.get("figures", [])):
        return None
    return stored


def _summary(entries: Mapping[str, Mapping[str, Any]]) -> dict[str, int]:
    """The run's counts; ``targets``, ``met`` and ``missed`` count reproduction targets only.

    Software checks (targets of kind ``"software"``) are counted apart, in ``software_checks``
    and ``software_checks_met``, and never enter the tally of reproduced results.
    """
    targets = [t for e in entries.values() for t in e["targets"]]
    reproduction = [t for t in targets if is_reproduction(t)]
    software = [t for t in targets if not is_reproduction(t)]
    met = sum(bool(t["meets_target"]) for t in reproduction)
    failed = sum(e["status"] == "failed" for e in entries.values())
    return {
        "experiments": len(entries),
        "ok": len(entries) - failed,
        "failed": failed,
        "targets": len(reproduction),
        "met": met,
        "missed": len(reproduction) - met,
        "software_checks": len(software),
        "software_checks_met": sum(bool(t["meets_target"]) for t in software),
    }


def _summary_line(exp_id: str, entry: Mapping[str, Any]) -> str:
    if entry["status"] == "failed":
        return f"{exp_id}: FAILED after {entry['seconds']:.1f} s: {entry['error']}"
    how = "cached" if entry["cached"] else f"{entry['seconds']:.1f} s"
    return f"{exp_id}: ok ({how}), {targets_status(entry['targets'])}"


def _logger(progress: bool | None) -> Callable[[str], None]:
    if progress is False:
        return lambda message: None
    return lambda message: tqdm.write(message, file=sys.stderr)


def machine_info(executor_line: str) -> dict[str, Any]:
    """Describe the machine for ``results.json``: platform, Python, CPU model, cores, executor."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    info: dict[str, Any] = {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpu": cpu,
        "cpu_count": usable_cpus(),
        "executor": executor_line,
    }
    for package in ("numpy", "torch"):
        try:
            info[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            info[package] = None
    return info


# --------------------------------------------------------------------------- code fingerprint


def code_fingerprint(fn: Callable[..., Any]) -> str:
    """A hash of the source an experiment's result depends on.

    Covers the module that defines ``fn``, every ``anticipation`` module it imports (directly
    or through other ``anticipation`` modules, at module level or inside functions), the
    packages' ``__init__`` files on the way, and the package's data files (shipped scenes).
    Third-party code is not covered: a result computed with another numpy stays valid.

    Args:
        fn: the experiment's ``run`` function.

    Returns:
        16 hex digits.
    """
    root = Path(anticipation.__file__).resolve().parent
    while isinstance(fn, functools.partial):
        fn = fn.func
    start = getattr(fn, "__module__", None) or type(fn).__module__
    files: set[Path] = set()
    seen: set[str] = set()
    todo = [start]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        path = _module_file(name, root)
        if path is None:
            continue
        files.add(path)
        todo.extend(_parents(name))
        todo.extend(_imports(path, name))
    files.update(p for p in root.rglob("*") if p.is_file() and _is_data_file(p))
    digest = hashlib.sha256()
    for path in sorted(files):
        try:
            label = path.relative_to(root).as_posix()
        except ValueError:
            label = path.name
        digest.update(label.encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def _is_data_file(path: Path) -> bool:
    return "__pycache__" not in path.parts and path.suffix in {".yaml", ".yml", ".json"}


def _module_file(name: str, root: Path) -> Path | None:
    """The source file of module ``name``: inside the package by its path, else its ``__file__``."""
    if name == "anticipation" or name.startswith("anticipation."):
        base = root.joinpath(*name.split(".")[1:])
        for candidate in (base.with_suffix(".py"), base / "__init__.py"):
            if candidate.is_file():
                return candidate
        return None
    module = sys.modules.get(name)
    file = getattr(module, "__file__", None)
    return Path(file).resolve() if file and str(file).endswith(".py") else None


def _parents(name: str) -> list[str]:
    parts = name.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts))]


def _imports(path: Path, module: str) -> list[str]:
    """``anticipation`` modules that ``path`` (the source of ``module``) imports anywhere."""
    try:
        tree = ast.parse(path.read_text("utf-8"), filename=str(path))
    except (OSError, SyntaxError, ValueError):
        return []
    is_package = path.name == "__init__.py"
    names: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.extend(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = module.split(".")
                keep = len(parts) - node.level + (1 if is_package else 0)
                base = ".".join(parts[:keep] + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            names.append(base)
            names.extend(f"{base}.{alias.name}" for alias in node.names)
    return [n for n in names if n == "anticipation" or n.startswith("anticipation.")]
