"""The one place where an error of a command becomes a message (``anticipation.cli.main``).

A command that fails on its input or its environment prints one line, ``anticipation: error:
...`` naming the file (and the field, where the library's message does), and exits with status
2; no traceback. Covered: every :class:`~anticipation.errors.AnticipationError`, ``OSError``
(missing or unreadable files, permissions, a full disk, a directory where a file is expected),
``MemoryError``, ``RecursionError``, and the errors of h5py, safetensors and rosbags (looked up
by name in ``sys.modules``: a library that was never imported cannot have raised). Ctrl-C and
SIGTERM exit with 130 and say what resumes.
"""

from __future__ import annotations

import errno
import reprlib
import sys

from anticipation.errors import AnticipationError

# module -> exception class names of the libraries the commands read and write files with
LIBRARY_ERRORS = {
    "safetensors": ("SafetensorError",),
    "rosbags.highlevel": ("AnyReaderError",),
    "rosbags.rosbag1": ("ReaderError",),
    "rosbags.rosbag2": ("ReaderError",),
    "rosbags.serde": ("SerdeError",),
    "rosbags.typesys": ("TypesysError",),
    "h5py": (),  # h5py raises OSError, KeyError or ValueError subclasses; OSError is caught
}

INTERRUPTED = (
    "interrupted; the temporary files of the output being written were removed. Rerun the "
    "same command to continue: collect resumes from OUT.partial/, train forward from its "
    "--checkpoint DIR, reproduce from DIR/cache"
)
"""The Ctrl-C message of a command that sets no ``interrupt_message`` of its own."""

_SHORT = reprlib.Repr()
_SHORT.maxstring = 300
_SHORT.maxother = 300


def library_errors() -> tuple[type[BaseException], ...]:
    """The error classes of :data:`LIBRARY_ERRORS` among the modules imported so far."""
    found: list[type[BaseException]] = []
    for module, names in LIBRARY_ERRORS.items():
        mod = sys.modules.get(module)
        for name in names:
            cls = getattr(mod, name, None) if mod is not None else None
            if isinstance(cls, type) and issubclass(cls, BaseException):
                found.append(cls)
    return tuple(found)


def _short(text: str) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= 400 else text[:397] + "..."


def describe(exc: BaseException) -> str:
    """One line for a failure of a command (without the ``anticipation: error:`` prefix)."""
    if isinstance(exc, AnticipationError):
        return _short(str(exc))
    if isinstance(exc, MemoryError):
        return (
            "out of memory; use a smaller --scale or fewer images/patterns, or free memory "
            "and rerun"
        )
    if isinstance(exc, RecursionError):
        return "an input is nested too deeply to be read (RecursionError); check the input files"
    if isinstance(exc, OSError):
        where = exc.filename if exc.filename is not None else None
        reason = exc.strerror or _short(str(exc)) or type(exc).__name__
        if exc.errno in (errno.ENOSPC, errno.EDQUOT):
            reason = "no space left on the device; free space and rerun (temporary files removed)"
        elif isinstance(exc, PermissionError):
            reason = f"{reason}; check the file's permissions"
        elif isinstance(exc, IsADirectoryError):
            reason = f"{reason}; a file was expected"
        head = f"{_SHORT.repr(str(where))[1:-1]}: " if where is not None else ""
        return _short(f"{head}{reason} ({type(exc).__name__})")
    return _short(f"{type(exc).__name__}: {exc}")


def handled_errors() -> tuple[type[BaseException], ...]:
    """What :func:`anticipation.cli.main` turns into a message and exit status 2."""
    return (AnticipationError, OSError, MemoryError, RecursionError, *library_errors())
