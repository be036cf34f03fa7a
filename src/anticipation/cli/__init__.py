"""The ``anticipation`` command.

Each area of the library owns one module here that adds its commands (DESIGN.md, "Command
line"): ``world`` (show), ``explore`` (collect, import-bag), ``p1`` (train forward|denoiser),
``p1_judge`` (judge distance|dead-end), ``p2`` (train sector, judge center), ``p2_plan`` (plan
goal), ``p3`` (train ctrnn, p3), ``reproduce``. Every module has ``register(commands, train,
judge)``; handlers are set with ``parser.set_defaults(handler=fn)`` and get the parsed
``argparse.Namespace``.

Building the parser imports nothing heavy (no torch, h5py, models or experiments): the
registration modules import those inside their handlers, so ``--help`` answers at once.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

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
    try:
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
    return int(result or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
