"""``anticipation reproduce``: run every experiment of the three papers and write the report.

Usage::

    anticipation reproduce [--scale tiny|quick|paper] [--only p1|p2|p3|EXPERIMENT_ID[,...]]
                           [--forward p1,transport]
                           [--out DIR] [--seed N] [--workers N | --scheduler [tcp://]HOST:PORT]
                           [--rerun] [--quiet]

Writes ``DIR/report.html``, ``DIR/report.md``, ``DIR/figures/`` and ``DIR/results.json``
(format: ``docs/results-json.md``), caching every stage under ``DIR/cache`` so that a second
run, or a run after Ctrl-C, continues where the last one stopped. Exit status 0 when every
experiment ran (targets may still be missed; the report says which), 1 when an experiment
failed, 2 on a bad option, 130 on Ctrl-C.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from pathlib import Path

from anticipation.cli import _checks as C
from anticipation.scales import SCALES

SCALE_HELP = {
    "tiny": "seconds per paper; only for the end-to-end test, the numbers mean nothing",
    "quick": "the default: every experiment with smaller data, fewer epochs and fewer runs "
    "(tens of minutes on 2 cores; the README lists measured times)",
    "paper": "the papers' sizes (hours)",
}


def _scheduler(text: str) -> str:
    """``--scheduler``: a Dask address; ``HOST:PORT`` becomes ``tcp://HOST:PORT``."""
    from anticipation.errors import ConfigError
    from anticipation.experiments.driver.reproduce import scheduler_address

    try:
        return scheduler_address(text)
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--scheduler must be ")) from None


def register(
    commands: argparse._SubParsersAction,
    train: argparse._SubParsersAction,
    judge: argparse._SubParsersAction,
) -> None:
    """Add ``reproduce`` to the top-level commands."""
    parser = commands.add_parser(
        "reproduce",
        help="run every experiment of the three papers and write the report",
        description="Collect the data, train the models and run every experiment of P1, P2 "
        "and P3; write DIR/report.html, DIR/report.md, DIR/figures/ and DIR/results.json. "
        "Every stage is cached under DIR/cache: a second run reuses what is valid and an "
        "interrupted run continues where it stopped.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="scales:\n"
        + "\n".join(f"  {name:6s} {text}" for name, text in SCALE_HELP.items())
        + "\n\nexit status: 0 all experiments ran, 1 an experiment failed, 2 bad option, "
        "130 interrupted",
    )
    parser.add_argument(
        "--scale", choices=SCALES, default="quick", help="problem sizes (default: quick)"
    )
    parser.add_argument(
        "--only",
        action="append",
        metavar="SELECTOR",
        help="run only a paper (p1, p2, p3) or an experiment id (e.g. p2.fig10); repeat the "
        "option or separate with commas",
    )
    parser.add_argument(
        "--forward",
        default="p1,transport",
        metavar="MODELS",
        help="forward models P1's experiments run with, comma-separated (default: "
        "p1,transport; p1 is P1's Eq. 1, transport adds the <id>.transport twins)",
    )
    parser.add_argument(
        "--out",
        default="reproduction",
        metavar="DIR",
        help="output directory (default: ./reproduction)",
    )
    C.add_seed(parser, "seed of the whole run")
    C.add_device(parser, workers=True)
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=C.int_in(0, 1024),
        default=None,
        metavar="N",
        help="local processes for independent runs (default: one per core; 0 or 1: in this "
        "process)",
    )
    where.add_argument(
        "--scheduler",
        type=_scheduler,
        metavar="ADDR",
        help="run independent runs on a Dask cluster, e.g. 10.0.0.5:8786 or tcp://10.0.0.5:8786 "
        "(HOST:PORT means tcp, as in Dask); Dask exchanges pickles, so use only a cluster you "
        "trust",
    )
    parser.add_argument(
        "--rerun",
        action="store_true",
        help="rerun every experiment even when its stored result is valid (stages stay cached)",
    )
    parser.add_argument(
        "--quiet", action="store_true", help="no progress bars or log lines (errors still print)"
    )
    parser.set_defaults(handler=run)


def _only_for_forward_models(only: list[str] | None, forward: str) -> list[str] | None:
    """``--only`` narrowed to the experiments of the ``--forward`` models (ids, or unchanged).

    Raises:
        ConfigError: an unknown forward model name.
    """
    from anticipation.errors import ConfigError
    from anticipation.models.registry import FORWARD_MODEL_NAMES

    names = [n.strip() for n in forward.split(",") if n.strip()]
    allowed = tuple(FORWARD_MODEL_NAMES)
    bad = [n for n in names if n not in allowed]
    if bad or not names:
        raise ConfigError(
            f"--forward {forward!r}: allowed models are {', '.join(allowed)} (comma-separated)"
        )
    if set(allowed) <= set(names):
        return only  # every model: nothing to narrow (and no experiment module imported)
    from anticipation.experiments.driver.reproduce import discover, select_experiments
    from anticipation.experiments.p1.variants import forward_of

    experiments, _ = discover()
    return [e.id for e in select_experiments(experiments, only) if forward_of(e.id) in names]


def check_out_dir(out: str) -> None:
    """``--out`` checked before any work, as every command's output is (``_checks.check_out``).

    The directory is reused by later runs (its cache), so an existing one is fine; a file
    there, a path under a file, or a place where nothing can be written is refused at once.

    Raises:
        ConfigError: as :func:`anticipation.cli._checks.check_out` for ``--out`` (a
            directory) and for ``--out``/``results.json`` (the write probe then runs inside an
            existing ``--out``).
    """
    C.check_out(out, "dir", force=True)
    C.check_out(Path(out) / "results.json", "file", force=True)


def _terminated(signum: int, frame: object) -> None:
    raise KeyboardInterrupt(f"terminated by signal {signum}")


def run(args: argparse.Namespace) -> int:
    """Handle ``anticipation reproduce``; return the exit status (1 if an experiment failed).

    SIGTERM (``timeout``, a batch scheduler's time limit) is handled like Ctrl-C: the
    temporary files of the stage being built are removed and the worker processes shut down.
    """
    check_out_dir(args.out)
    from anticipation.experiments.driver.reproduce import reproduce

    only = _only_for_forward_models(args.only, args.forward)
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminated) if in_main_thread else None
    try:
        outcome = reproduce(
            args.out,
            scale=args.scale,
            seed=args.seed,
            only=only,
            workers=args.workers,
            scheduler=args.scheduler,
            rerun=args.rerun,
            progress=False if args.quiet else None,
        )
    finally:
        if in_main_thread:
            signal.signal(signal.SIGTERM, previous)
    summary = outcome.results["summary"]
    print(
        f"{summary['experiments']} experiments ({summary['failed']} failed), targets met "
        f"{summary['met']}/{summary['targets']}, {outcome.results['seconds']['total']:.1f} s"
    )
    print(f"report: {outcome.report_html}")
    print(f"        {outcome.report_md}")
    print(f"results: {outcome.results_path}")
    if outcome.failed:
        print(
            "anticipation: error: failed: " + ", ".join(outcome.failed) + " (see the report)",
            file=sys.stderr,
        )
        return 1
    return 0
