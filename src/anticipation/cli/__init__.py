"""The ``anticipation`` command.

Each area of the library owns one module here that adds its commands (the README's "The other
commands" shows them in use): ``world`` (show), ``explore`` (collect, import-bag), ``p1`` (train
forward|denoiser), ``p1_judge`` (judge distance|dead-end), ``p2`` (train sector, judge center),
``p2_plan`` (plan goal), ``p3`` (train ctrnn, p3), ``reproduce``. Every module has
``register(commands, train, judge)``; handlers are set with ``parser.set_defaults(handler=fn)``
and get the parsed ``argparse.Namespace``.

Building the parser imports nothing heavy (no torch, h5py, models or experiments): the
registration modules import those inside their handlers, so ``--help`` answers at once.

Every command that computes has ``--device`` and ``--threads`` (``_checks.add_device``);
:func:`main` applies them (:func:`anticipation.device.configure`) before the handler runs, so
no handler has to pass a device on: the models' default device and every worker process follow
the environment it sets.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Callable, Sequence

from anticipation import __version__

AREAS = ("world", "explore", "bag", "p1", "p1_judge", "p2", "p2_plan", "p3", "reproduce", "drive")


def build_parser() -> argparse.ArgumentParser:
    """Build the full argument parser with every area's commands."""
    parser = argparse.ArgumentParser(
        prog="anticipation",
        description="Perception and action selection by mental simulation (learned forward "
        "models of a robot's own sensorimotor experience).",
        epilog="exit status: 0 done, 1 an experiment failed (reproduce), 2 bad input, option "
        "or environment (one line names the file or option), 130 interrupted",
    )
    parser.add_argument("--version", action="version", version=f"anticipation {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    train = commands.add_parser("train", help="train a model from a dataset")
    train_kinds = train.add_subparsers(dest="kind", metavar="KIND", required=True)
    judge = commands.add_parser("judge", help="judge a scene by mental simulation")
    judge_kinds = judge.add_subparsers(dest="task", metavar="TASK", required=True)
    for area in AREAS:
        module = importlib.import_module(f"anticipation.cli.{area}")
        module.register(commands, train_kinds, judge_kinds)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status.

    The one place where failures become messages (``cli/_errors.py``): library errors, OS
    errors (permissions, a full disk, ...), memory and recursion errors, and the errors of
    h5py, safetensors and rosbags print one line ``anticipation: error: ...`` and give status 2,
    never a traceback. Ctrl-C gives 130 after the atomic writers have removed their temporary
    files; the message says what resumes.
    """
    from anticipation._atomic import sigterm_as_interrupt
    from anticipation.cli import _errors

    parser = build_parser()
    args = parser.parse_args(argv)
    restore = None
    try:
        if getattr(args, "device", None) is not None:
            restore = _configure_device(args)
        with sigterm_as_interrupt():  # a scheduler's SIGTERM cleans up like Ctrl-C
            result = args.handler(args)
    except KeyboardInterrupt:
        message = getattr(args, "interrupt_message", None) or _errors.INTERRUPTED
        print(f"anticipation: {message}", file=sys.stderr)
        return 130
    except BaseException as exc:
        if not isinstance(exc, _errors.handled_errors()):
            raise
        print(f"anticipation: error: {_errors.describe(exc)}", file=sys.stderr)
        return 2
    finally:
        if restore is not None:
            restore()
    return int(result or 0)


def _configure_device(args: argparse.Namespace) -> Callable[[], None]:
    """Apply ``--device``/``--threads``; warn when workers x threads oversubscribe the cores.

    Returns a function that puts the process's previous settings back (the environment
    variables and torch's thread count), so that an in-process caller of :func:`main` (a test,
    a notebook) keeps its own.
    """
    import os

    import torch

    from anticipation import device

    names = (device.DEVICE_ENV, device.THREADS_ENV)
    saved = {k: os.environ.get(k) for k in names}
    threads_before = torch.get_num_threads()

    def restore() -> None:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        if torch.get_num_threads() != threads_before:
            torch.set_num_threads(threads_before)

    try:
        _, threads = device.configure(args.device, getattr(args, "threads", None))
    except BaseException:
        restore()
        raise
    workers = getattr(args, "workers", None)
    if isinstance(workers, int) and getattr(args, "scheduler", None) is None:
        warning = device.check_threads(threads, workers)
        if warning:
            print(f"anticipation: warning: {warning}", file=sys.stderr)
    return restore


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
