"""Commands of the ``p1_judge`` area (filled in by the issue that builds it)."""

from __future__ import annotations

import argparse


def register(
    commands: argparse._SubParsersAction,
    train: argparse._SubParsersAction,
    judge: argparse._SubParsersAction,
) -> None:
    """Add this area's commands to the top-level, ``train`` and ``judge`` sub-parsers."""
