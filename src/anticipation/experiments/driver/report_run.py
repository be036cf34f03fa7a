"""What the report says about a run as a whole: the papers, their entries, the header, P1 §5.

:func:`run_lines` gives the report's header rows (scale, seed, machine, counts),
:func:`papers_of` and :func:`entries_of` the papers and experiments in report order, and
:func:`derived_rows` what P1 derives from two experiments. The names are importable from
:mod:`~anticipation.experiments.driver.report_format` too.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from anticipation.experiments.driver.report_cells import duration

__all__ = [
    "PAPER_TITLES",
    "derived_rows",
    "entries_of",
    "module_paper",
    "papers_of",
    "run_lines",
]

PAPER_TITLES = {
    "p1": "P1 — H. Hoffmann (2007), Perception through visuomotor anticipation in a mobile robot, "
    "Neural Networks 20, 22–33",
    "p2": "P2 — H. Hoffmann and R. Möller (2004), Action selection and mental transformation "
    "based on a chain of forward models",
    "p3": "P3 — E. Wieser and G. Cheng, Predictive action selector for generating meaningful "
    "robot behaviour from minimum amount of samples",
}
"""Section title of each paper."""


def module_paper(module: str) -> str:
    """The paper package of an experiment module (``anticipation.experiments.p2.fig4``: ``p2``)."""
    return module.removeprefix("anticipation.experiments.").split(".")[0]


def papers_of(results: Mapping[str, Any]) -> list[str]:
    """The papers with an experiment or a failed import in ``results``, in report order."""
    papers = {e["paper_id"] for e in results["experiments"].values()}
    papers |= {module_paper(err["module"]) for err in results["import_errors"]}
    return [p for p in PAPER_TITLES if p in papers]


def entries_of(results: Mapping[str, Any], paper: str) -> list[tuple[str, Mapping[str, Any]]]:
    """``(id, entry)`` of every experiment of ``paper``, in run order."""
    return [(i, e) for i, e in results["experiments"].items() if e["paper_id"] == paper]


def run_lines(results: Mapping[str, Any]) -> list[tuple[str, str]]:
    """The report's header rows: scale, seed, version, machine, executor, counts."""
    machine = results["machine"]
    summary = results["summary"]
    return [
        ("scale", results["scale"]),
        ("seed", str(results["seed"])),
        ("anticipation version", results["version"]),
        ("started (UTC)", results["started_utc"]),
        ("total wall time", duration(results["seconds"]["total"])),
        (
            "machine",
            f"{machine['cpu']}, {machine['cpu_count']} usable cores; {machine['platform']}; "
            f"Python {machine['python']}"
            + (f", torch {machine['torch']}" if machine.get("torch") else "")
            + (
                f"; small batches on the {machine['cpu_kernels']} CPU kernels"
                if machine.get("cpu_kernels")
                else ""
            ),
        ),
        ("independent runs on", machine["executor"]),
        (
            "experiments",
            f"{summary['experiments']} run, {summary['ok']} ok, {summary['failed']} failed"
            + (
                f", {len(results['import_errors'])} modules failed to import"
                if results["import_errors"]
                else ""
            ),
        ),
        (
            "reproduction targets",
            f"{summary['met']} of {summary['targets']} met, {summary['missed']} missed"
            + (
                f" (software checks, not counted: {summary['software_checks_met']} of "
                f"{summary['software_checks']} passed)"
                if summary.get("software_checks")
                else ""
            ),
        ),
    ]


def derived_rows(results: Mapping[str, Any]) -> list[tuple[str, Any, Any]]:
    """(quantity, paper, this run) for what P1 derives from two experiments, where both ran.

    P1 §5: "the number of forward prediction steps [of the recursive search] was on average
    about 30 times higher than for obstacle avoidance" (8001 at depth 10 against 265, both
    totals over the 16 set-ups). Computed from ``p1.fig16``'s steps per training run at depth
    10 and ``p1.fig13``'s per-run totals (the mean over the runs both searched), once for Eq. 1
    and once for each forward-model twin (``p1.fig16.transport`` with ``p1.fig13.transport``);
    a pair is absent when either did not run, failed, or lacks those values.
    """
    exps = results.get("experiments") or {}
    rows = []
    for suffix in ("", *sorted({k[len("p1.fig16") :] for k in exps if k.startswith("p1.fig16.")})):
        search, avoid = exps.get(f"p1.fig16{suffix}"), exps.get(f"p1.fig13{suffix}")
        if not (search and avoid and search["status"] == avoid["status"] == "ok"):
            continue
        s_runs = (search.get("values") or {}).get("steps_total_depth10_per_run")
        a_runs = ((avoid.get("values") or {}).get("steps_total") or {}).get("per_run")
        if not (isinstance(s_runs, list) and isinstance(a_runs, list) and s_runs and a_runs):
            continue
        n = min(len(s_runs), len(a_runs))
        s_mean, a_mean = sum(s_runs[:n]) / n, sum(a_runs[:n]) / n
        ratio = s_mean / a_mean if a_mean > 0 else None
        model = f" [{suffix[1:]} model]" if suffix else ""
        rows.append(
            (
                "P1 §5: prediction steps of the recursive search (depth 10) / of the obstacle "
                f"avoidance, 16 set-ups, mean over {n} training run(s){model}",
                "about 30 (8001 / 265)",
                ratio,
            )
        )
    return rows
