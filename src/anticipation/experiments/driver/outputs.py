"""What a run writes: the ``results.json`` document, its summary, the machine, and the files.

:func:`results_document` assembles the document (format:
:mod:`~anticipation.experiments.driver.schema`, ``docs/results-json.md``) from the entries of
the experiments; :func:`write_outputs` writes it and then the reports, in the order that keeps
``results.json`` and the reports describing the same run when a write fails;
:class:`ReproduceOutcome` is what a run hands back (the document and the paths written).
"""

from __future__ import annotations

import json
import platform
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

from tqdm.auto import tqdm

from anticipation import __version__
from anticipation._atomic import write_text_atomic
from anticipation.experiments.driver.report_targets import is_reproduction, targets_status
from anticipation.experiments.driver.schema import FORMAT_VERSION
from anticipation.experiments.sweep import usable_cpus

__all__ = [
    "REPORT_FILES",
    "RESULTS_FILE",
    "ReproduceOutcome",
    "logger",
    "machine_info",
    "results_document",
    "summary",
    "summary_line",
    "write_outputs",
]

RESULTS_FILE = "results.json"
REPORT_FILES = ("report.html", "report.md")


@dataclass
class ReproduceOutcome:
    """What :func:`~anticipation.experiments.driver.reproduce.reproduce` produced.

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


def results_document(
    *,
    scale: str,
    seed: int,
    executor_line: str,
    started_utc: str,
    only: list[str] | None,
    discover_seconds: float,
    entries: dict[str, dict[str, Any]],
    import_errors: list[dict[str, str]],
) -> dict[str, Any]:
    """The ``results.json`` document of a run; ``seconds.total`` and ``seconds.report`` are 0.

    The stage times are summed over the experiments by stage name (a stage two experiments use
    counts where it was built); the caller fills in the report's and the total time once the
    reports are rendered.
    """
    stage_seconds: dict[str, float] = {}
    for entry in entries.values():
        for stage in entry["stages"]:
            name = stage["stage"]
            stage_seconds[name] = stage_seconds.get(name, 0.0) + stage["seconds"]
    return {
        "format_version": FORMAT_VERSION,
        "scale": scale,
        "seed": seed,
        "version": __version__,
        "machine": machine_info(executor_line),
        "started_utc": started_utc,
        "only": only,
        "seconds": {
            "total": 0.0,
            "discover": round(discover_seconds, 3),
            "stages": {k: round(v, 3) for k, v in stage_seconds.items()},
            "experiments": {k: round(e["seconds"], 3) for k, e in entries.items()},
            "report": 0.0,
        },
        "summary": summary(entries),
        "import_errors": import_errors,
        "experiments": entries,
    }


def write_outputs(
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


def summary(entries: Mapping[str, Mapping[str, Any]]) -> dict[str, int]:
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


def summary_line(exp_id: str, entry: Mapping[str, Any]) -> str:
    """The log line of one finished experiment (``p1.fig7: ok (3.2 s), targets met 2/3``)."""
    if entry["status"] == "failed":
        return f"{exp_id}: FAILED after {entry['seconds']:.1f} s: {entry['error']}"
    how = "cached" if entry["cached"] else f"{entry['seconds']:.1f} s"
    return f"{exp_id}: ok ({how}), {targets_status(entry['targets'])}"


def logger(progress: bool | None) -> Callable[[str], None]:
    """Where the run's log lines go: stderr beside the progress bars, nowhere when ``False``."""
    if progress is False:
        return lambda message: None
    return lambda message: tqdm.write(message, file=sys.stderr)


def machine_info(executor_line: str) -> dict[str, Any]:
    """Describe the machine for ``results.json`` (platform, CPU, versions, CPU kernels).

    Platform, Python, CPU model, usable cores, executor, the numpy / torch / Numba versions and
    which CPU kernels small batches take (``cpu_kernels``).
    """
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
    for package in ("numpy", "torch", "numba"):
        try:
            info[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            info[package] = None
    info["cpu_kernels"] = _cpu_kernels()
    return info


def _cpu_kernels() -> str:
    """Which CPU path small batches take (``models/cpu_kernels.py``): ``numba`` or ``torch``."""
    from anticipation.models import cpu_kernels

    choice = cpu_kernels.kernel_choice()
    return "numba" if choice != "torch" and cpu_kernels.numba_available() else "torch"
