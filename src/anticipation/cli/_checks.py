"""Checks shared by the commands: bounded option values and output paths (checked first).

Every option with a number has a declared range (:func:`int_in`, :func:`float_in`); argparse
prints the option, the range and the bad value. Every ``--out`` is checked before any work
starts (:func:`check_out`): an existing output is replaced only with ``--force``, a directory
where a file is expected (or the reverse) and a place that cannot be written are refused.
This module is imported to build the parser, so it imports nothing heavy.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
from pathlib import Path

from anticipation.errors import ConfigError

SEED_HIGH = 2**32
"""Seeds are integers in ``[0, 2**32)`` (NumPy's seed range; stored in manifests and HDF5)."""
MAX_EPOCHS = 100_000
"""The most training epochs a command accepts (P1's recipe is 2 000, P3's 6 000)."""


def int_in(low: int, high: int | None = None):
    """An argparse ``type`` for an integer in ``[low, high]`` (``high`` ``None``: no cap)."""
    allowed = f"an integer >= {low}" + (f" and <= {high}" if high is not None else "")

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {allowed}; got {text!r}") from None
        if value < low or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"must be {allowed}; got {text!r}")
        return value

    parse.__name__ = "int"
    return parse


def float_in(low: float, high: float | None = None, *, open_high: bool = False):
    """An argparse ``type`` for a finite number in ``[low, high]`` (``[low, high)``)."""
    allowed = f"a finite number >= {low:g}"
    if high is not None:
        allowed += f" and {'<' if open_high else '<='} {high:g}"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {allowed}; got {text!r}") from None
        too_high = high is not None and (value >= high if open_high else value > high)
        if not math.isfinite(value) or value < low or too_high:
            raise argparse.ArgumentTypeError(f"must be {allowed}; got {text!r}")
        return value

    parse.__name__ = "float"
    return parse


seed_type = int_in(0, SEED_HIGH - 1)
"""The argparse ``type`` of every ``--seed``."""


def add_seed(parser: argparse.ArgumentParser, help: str = "seed of all randomness") -> None:
    """Add ``--seed N`` (default 0, range ``[0, 2**32)``)."""
    parser.add_argument(
        "--seed",
        type=seed_type,
        default=0,
        metavar="N",
        help=f"{help} (an integer in [0, 2**32); default 0)",
    )


DEVICE_CHOICES = ("cpu", "cuda", "auto")
"""``--device`` values (the same as :data:`anticipation.device.DEVICES`; a test checks it)."""


def add_device(parser: argparse.ArgumentParser, workers: bool = False) -> None:
    """Add ``--device cpu|cuda|auto`` and ``--threads N`` to a command that computes.

    :func:`anticipation.cli.main` applies them before the handler runs
    (:func:`anticipation.device.configure`), so the handler's models train and predict on the
    device and every worker process inherits the choice. ``workers``: the command also has
    ``--workers`` (the help then speaks of threads per worker).
    """
    parser.add_argument(
        "--device",
        choices=DEVICE_CHOICES,
        default="auto",
        help="where the models train and simulate: cpu, cuda (an NVIDIA GPU; an error where "
        "torch sees none) or auto (cuda when torch sees a GPU, else cpu; default). Model files "
        "are the same whichever device wrote them",
    )
    per = " per worker process" if workers else ""
    parser.add_argument(
        "--threads",
        type=int_in(1),
        default=None,
        metavar="N",
        help=f"torch CPU threads{per} (default 1: fastest for this project's small batched "
        "kernels, above all beside other busy processes; workers x threads should not exceed "
        "the cores). Another count can change the last bits of trained weights",
    )


def add_force(parser: argparse.ArgumentParser) -> None:
    """Add ``--force``: replace an existing ``--out``."""
    parser.add_argument(
        "--force", action="store_true", help="replace --out if it exists (default: refuse)"
    )


def check_epochs(epochs: int | None, option: str = "--epochs") -> None:
    """Refuse an epoch count outside ``[1, MAX_EPOCHS]`` (``None``: the recipe's)."""
    if epochs is not None and not 1 <= epochs <= MAX_EPOCHS:
        raise ConfigError(f"{option} must be an integer in [1, {MAX_EPOCHS}]; got {epochs}")


def check_out(path: str | os.PathLike, kind: str, force: bool = False, option: str = "--out"):
    """Check an output path before the work: return it as a ``Path``.

    Args:
        path: the output.
        kind: ``"file"`` or ``"dir"``: what the command writes there.
        force: an existing output of the right kind may be replaced.
        option: the option's name, for the message.

    Raises:
        ConfigError: ``path`` exists (without ``force``), is of the other kind, or cannot be
            written (its nearest existing parent is not a directory or not writable).
    """
    out = Path(path)
    what = "a directory" if kind == "dir" else "a file"
    if out.exists() or out.is_symlink():
        if kind == "file" and out.is_dir():
            raise ConfigError(f"{option} {out}: is a directory; expected {what} path")
        if kind == "dir" and not out.is_dir():
            raise ConfigError(f"{option} {out}: is a file; expected {what} path")
        if not force:
            raise ConfigError(
                f"{option} {out}: exists; pass --force to replace it, or choose another path"
            )
    parent = out.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise ConfigError(f"{option} {out}: {parent} is not a directory; choose another path")
    try:  # a probe, not os.access: that says yes to root on a read-only place
        with tempfile.NamedTemporaryFile(dir=parent, prefix=".anticipation-probe-"):
            pass
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise ConfigError(
            f"{option} {out}: cannot write in {parent} ({reason}); choose a writable place"
        ) from None
    return out
