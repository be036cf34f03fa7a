"""The ``anticipation`` command.

Each area of the library owns one module here that adds its commands (DESIGN.md, "Command
line"): ``world`` (show), ``explore`` (collect, import-bag), ``p1`` (train forward|denoiser),
``p1_judge`` (judge distance|dead-end), ``p2`` (train sector, judge center, plan), ``p3`` (train
ctrnn, p3), ``reproduce``. Every module has ``register(commands, train, judge)``; handlers are set
with ``parser.set_defaults(handler=fn)`` and get the parsed ``argparse.Namespace``.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from anticipation import __version__
from anticipation.errors import AnticipationError

AREAS = ("world", "explore", "p1", "p1_judge", "p2", "p3", "reproduce")


def build_parser() -> argparse.ArgumentParser:
    """Build the full argument parser with every area's commands."""
    parser = argparse.ArgumentParser(
        prog="anticipation",
        description="Perception and action selection by mental simulation (learned forward "
        "models of a robot's own sensorimotor experience).",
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

    Library errors (bad input files, bad options) print one clear line and exit with status 2;
    Ctrl-C exits with 130 after the atomic writers have removed their temporary files.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        result = args.handler(args)
    except AnticipationError as exc:
        print(f"anticipation: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("anticipation: interrupted; no partial files were left behind", file=sys.stderr)
        return 130
    return int(result or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
