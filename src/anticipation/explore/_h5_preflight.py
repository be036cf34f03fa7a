"""Reading an untrusted HDF5 file's metadata in a child process first: a hang becomes an error.

Some corruptions make the HDF5 library itself loop forever. One flipped bit in the global heap
that holds a variable-length string attribute makes HDF5 2.0 (h5py 3.16) spin at 100 % CPU
inside ``H5Aread``; neither Ctrl-C nor SIGTERM can stop it, because the C call never returns to
Python. No check in the reading process can refuse such a file before reading it, so
:func:`preflight` lets a child process do every metadata read the loader will do, and more,
under a time limit:

* open the file; visit every object reachable through hard links, each once (soft and
  external links are not followed: they lead elsewhere, and the loader refuses them);
* for every object, read every attribute's value (HDF5's global heap, where the hang lies);
* for every array, read its type, shape, storage layout, filters and chunk index (the B-tree),
  but none of its data.

A file whose check finishes passes, whatever Python errors the child met on the way (the
loader itself reports those, with the file and the field named). A child that runs past the
time limit (it is then killed), is killed by a signal (a segfault) or cannot run refuses the
file with a :class:`~anticipation.errors.DatasetError` naming it. The reads are deterministic:
what the child read without hanging, the reading process reads without hanging too.

**Cost.** The child is started once per process (about 0.3 s: Python and h5py) and then kept
waiting for the next file, so each further check costs milliseconds; one that timed out or
crashed is replaced by a fresh one at the next check. A file that passed is remembered for the
rest of the process by the SHA-256 of its bytes, so loading it again costs one read of it.

**Settings** (environment variables; ``docs/datasets.md``):

* ``ANTICIPATION_H5_PREFLIGHT=0`` switches the check off (files you trust, or where a child
  process cannot be started);
* ``ANTICIPATION_H5_PREFLIGHT_TIMEOUT`` is the time limit of one file in seconds (default
  :data:`DEFAULT_TIMEOUT_S`).

By hand: ``python -m anticipation.explore._h5_preflight FILE`` runs the child's reads on one
file (exit status 0 when they finished).
"""

from __future__ import annotations

import atexit
import contextlib
import hashlib
import json
import os
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from anticipation.errors import ConfigError, DatasetError

ENV_SWITCH = "ANTICIPATION_H5_PREFLIGHT"
"""Environment variable: ``0`` switches the child-process check off."""
ENV_TIMEOUT = "ANTICIPATION_H5_PREFLIGHT_TIMEOUT"
"""Environment variable: the child's time limit in seconds."""
DEFAULT_TIMEOUT_S = 30.0
"""Default time limit. A valid file's metadata reads in well under a second (the child's own
start included); the limit only needs to stay clear of a heavily loaded machine."""
MAX_TIMEOUT_S = 24 * 3600.0
_MEMO_SIZE = 256
_MEMO: dict[tuple[int, str], None] = {}
_MEMO_LOCK = threading.Lock()
_CHILD = (
    "import json, sys; sys.path[:] = json.loads(sys.argv[1]); "
    "from anticipation.explore._h5_preflight import serve; sys.exit(serve())"
)
_ABOUT = (
    "a damaged or crafted file can make the HDF5 library loop forever or crash (e.g. a "
    "corrupted variable-length string attribute)"
)


def enabled() -> bool:
    """Whether :func:`preflight` runs the child (``ANTICIPATION_H5_PREFLIGHT`` is not ``0``)."""
    return os.environ.get(ENV_SWITCH, "1").strip() != "0"


def timeout_s() -> float:
    """The child's time limit: ``ANTICIPATION_H5_PREFLIGHT_TIMEOUT`` or the default.

    Raises:
        ConfigError: a value that is not a number of seconds in (0, 86400].
    """
    text = os.environ.get(ENV_TIMEOUT, "").strip()
    if not text:
        return DEFAULT_TIMEOUT_S
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0.0 < value <= MAX_TIMEOUT_S:  # NaN fails too
        raise ConfigError(
            f"environment variable {ENV_TIMEOUT}={text[:40]!r}; allowed: seconds in "
            f"(0, {MAX_TIMEOUT_S:.0f}]"
        )
    return value


def _fingerprint(path: Path) -> tuple[int, str] | None:
    """``(size, sha256)`` of the file's bytes, or ``None`` if it cannot be read.

    The same bytes read by the same library take the same path through HDF5, so a file that
    passed once passes again; no time stamp is trusted (their resolution is coarse).
    """
    h = hashlib.sha256()
    size = 0
    try:
        with open(path, "rb") as fh:
            while block := fh.read(1 << 20):
                h.update(block)
                size += len(block)
    except OSError:
        return None
    return size, h.hexdigest()


def _last_line(text: str) -> str:
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    line = lines[-1] if lines else "no message"
    return line if len(line) <= 200 else line[:199] + "…"


class _Worker:
    """The child process: reads one JSON request per line, answers ``ok`` when done."""

    def __init__(self, command: list[str]) -> None:
        self.command = command
        self.owner = os.getpid()
        self.errors = tempfile.TemporaryFile()  # its stderr: never a pipe that could fill up
        self.proc = subprocess.Popen(
            command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self.errors, bufsize=0
        )

    def usable(self, command: list[str]) -> bool:
        return self.owner == os.getpid() and self.command == command and self.proc.poll() is None

    def ask(self, path: str, limit: float) -> str:
        """``"ok"``, ``"timeout"`` (the child is then killed) or ``"died"``."""
        assert self.proc.stdin is not None and self.proc.stdout is not None
        request = (json.dumps({"path": path, "limit": limit}) + "\n").encode()
        try:
            while request:
                request = request[os.write(self.proc.stdin.fileno(), request) :]
        except OSError:  # it died since the last request
            return "died"
        fd, answer = self.proc.stdout.fileno(), b""
        deadline = time.monotonic() + limit
        try:
            while not answer.endswith(b"\n"):
                left = deadline - time.monotonic()
                if left <= 0 or not select.select([fd], [], [], left)[0]:
                    self.kill()
                    return "timeout"
                chunk = os.read(fd, 4096)
                if not chunk:
                    return "died"
                answer += chunk
        except BaseException:  # Ctrl-C while it reads: a hung child must not outlive us
            self.kill()
            raise
        return "ok" if answer == b"ok\n" else "died"

    def status(self) -> int:
        try:
            return self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.kill()
            return self.proc.wait()

    def last_error_line(self) -> str:
        try:
            self.errors.seek(0)
            text = self.errors.read()[-4000:].decode("utf-8", "replace")
        except OSError:
            text = ""
        return _last_line(text)

    def kill(self) -> None:
        with contextlib.suppress(OSError):
            self.proc.kill()
        with contextlib.suppress(OSError, subprocess.TimeoutExpired):
            self.proc.wait(timeout=10)

    def close(self) -> None:
        if self.owner != os.getpid():
            return  # a forked copy: the process that started the child closes it
        with contextlib.suppress(OSError):
            if self.proc.stdin is not None:
                self.proc.stdin.close()  # end of input: the child exits
        try:
            self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.kill()
        with contextlib.suppress(OSError):
            if self.proc.stdout is not None:
                self.proc.stdout.close()
        with contextlib.suppress(OSError):
            self.errors.close()


_WORKER: _Worker | None = None
_WORKER_LOCK = threading.Lock()
_FORKED: list[_Worker] = []


def _command() -> list[str]:
    # -I: no PYTHON* variables, no user site, no current directory on the path; the child gets
    # the parent's own sys.path instead, so it reads with the same h5py and HDF5
    return [sys.executable, "-I", "-c", _CHILD, json.dumps(sys.path)]


def _check(path: str, source: str, limit: float) -> None:
    """One file through the child (started or replaced as needed); raise if it did not pass."""
    global _WORKER
    command = _command()
    with _WORKER_LOCK:
        for attempt in (1, 2):
            if _WORKER is None or not _WORKER.usable(command):
                if _WORKER is not None:
                    _WORKER.close()
                _WORKER = None
                try:
                    _WORKER = _Worker(command)
                except OSError as exc:
                    raise DatasetError(
                        f"{source}: cannot start the process that checks HDF5 files before "
                        f"reading them ({type(exc).__name__}: {exc}); for a trusted file, skip "
                        f"the check with {ENV_SWITCH}=0"
                    ) from None
                fresh = True
            else:
                fresh = False
            answer = _WORKER.ask(path, limit)
            if answer == "ok":
                return
            worker, _WORKER = _WORKER, None
            if answer == "timeout":
                worker.close()
                raise DatasetError(
                    f"{source}: reading its HDF5 metadata did not finish within {limit:g} s; "
                    f"refused: {_ABOUT}. A trusted file on a very slow disk may get more time "
                    f"with {ENV_TIMEOUT}=SECONDS, or skip this check with {ENV_SWITCH}=0"
                )
            code = worker.status()
            message = worker.last_error_line()
            worker.close()
            if not fresh and attempt == 1:
                continue  # it may have died before this file (killed from outside): once more
            if code < 0:
                try:
                    name = signal.Signals(-code).name
                except ValueError:
                    name = f"signal {-code}"
                raise DatasetError(
                    f"{source}: reading its HDF5 metadata crashed the checking process "
                    f"({name}); refused: {_ABOUT}"
                )
            raise DatasetError(
                f"{source}: the check of its HDF5 metadata failed (exit status {code}: "
                f"{message}); for a trusted file, skip the check with {ENV_SWITCH}=0"
            )


def preflight(path: str | os.PathLike, source: str | None = None) -> None:
    """Refuse ``path`` if reading its HDF5 metadata hangs or crashes a child process.

    A no-op when switched off (:func:`enabled`) and for a file whose bytes passed before in this
    process (the same size and SHA-256: a copy or a reload of an unchanged file costs one read).

    Args:
        path: the HDF5 file (it should exist; a missing file is left to the caller's open).
        source: the file's name in messages (default: ``path``).

    Raises:
        DatasetError: the child ran past :func:`timeout_s`, was killed by a signal, failed to
            run, or could not be started; the message names the file.
        ConfigError: ``ANTICIPATION_H5_PREFLIGHT_TIMEOUT`` is not a valid number of seconds.
    """
    if not enabled():
        return
    path = Path(path)
    source = str(path) if source is None else source
    key = _fingerprint(path)
    if key is None:
        return  # the caller's own open reports the missing or unreadable file
    with _MEMO_LOCK:
        if key in _MEMO:
            return
    _check(os.path.abspath(path), source, timeout_s())
    with _MEMO_LOCK:
        if len(_MEMO) >= _MEMO_SIZE:
            _MEMO.pop(next(iter(_MEMO)))
        _MEMO[key] = None


def forget() -> None:
    """Forget which files passed and stop the child (tests; a new one starts when needed)."""
    global _WORKER
    with _MEMO_LOCK:
        _MEMO.clear()
    with _WORKER_LOCK:
        if _WORKER is not None:
            _WORKER.close()
        _WORKER = None


def _after_fork_in_child() -> None:
    """A forked process starts its own child when it needs one; the parent's stays the parent's."""
    global _WORKER, _WORKER_LOCK, _MEMO_LOCK
    _WORKER_LOCK, _MEMO_LOCK = threading.Lock(), threading.Lock()
    if _WORKER is not None:
        _FORKED.append(_WORKER)
    _WORKER = None


atexit.register(forget)
if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork_in_child)


# --------------------------------------------------------------------------- the child


def _quietly(fn: Any, *args: Any) -> Any:
    """``fn(*args)``, or ``None`` on any error (the loader reports errors; the child only reads)."""
    try:
        return fn(*args)
    except Exception:
        return None


def _read_attributes(obj: Any) -> None:
    names = _quietly(list, obj.attrs) or []
    for name in names:
        _quietly(obj.attrs.__getitem__, name)


def _read_dataset_metadata(dset: Any) -> None:
    _quietly(lambda: (dset.dtype, dset.shape, dset.chunks, dset.is_virtual))
    plist = _quietly(dset.id.get_create_plist)
    if plist is not None:
        _quietly(plist.get_external_count)
        n_filters = _quietly(plist.get_nfilters) or 0
        for i in range(n_filters):
            _quietly(plist.get_filter, i)
    _quietly(dset.id.get_storage_size)
    if _quietly(lambda: dset.chunks) is not None:
        _quietly(_walk_chunks, dset)


def _walk_chunks(dset: Any) -> None:
    """Visit the chunk index (the B-tree) of a chunked array: every chunk's place, no data."""
    if hasattr(dset.id, "chunk_iter"):  # h5py >= 3.8 with HDF5 >= 1.14
        dset.id.chunk_iter(lambda info: None)
    else:  # pragma: no cover - older h5py
        for i in range(dset.id.get_num_chunks()):
            dset.id.get_chunk_info(i)


def _object_key(h5py: Any, obj: Any, name: str) -> Any:
    info = _quietly(h5py.h5o.get_info, obj.id)
    return name if info is None else (info.fileno, info.addr)


def check_file(path: str) -> None:
    """The child's work: every metadata read of :func:`preflight`'s list (errors ignored).

    The walk goes on past every error (a group that cannot be listed, an object that cannot be
    opened), follows hard links only and visits each object once.
    """
    import h5py

    try:
        f = h5py.File(path, "r")
    except Exception:
        return  # the loader's own open reports it
    with f:
        seen = {_object_key(h5py, f, "/")}
        todo: list[Any] = [f]
        while todo:
            obj = todo.pop()
            _read_attributes(obj)
            if isinstance(obj, h5py.Dataset):
                _read_dataset_metadata(obj)
            if not isinstance(obj, h5py.Group):
                continue
            for name in _quietly(list, obj) or []:
                link = _quietly(lambda g=obj, n=name: g.get(n, getlink=True))
                if not isinstance(link, h5py.HardLink):
                    continue  # soft and external links lead elsewhere; the loader refuses them
                child = _quietly(obj.__getitem__, name)
                if child is None:
                    continue
                key = _object_key(h5py, child, f"{obj.name}/{name}")
                if key not in seen:
                    seen.add(key)
                    todo.append(child)


def serve(stdin: Any = None, stdout: Any = None) -> int:
    """The child's loop: one JSON request ``{"path", "limit"}`` a line, ``ok`` a line back.

    Each file gets an alarm a little past its limit with the default action (the process
    ends): a child whose parent was killed while the child hung does not spin on forever.
    """
    stdin = sys.stdin.buffer if stdin is None else stdin
    stdout = sys.stdout.buffer if stdout is None else stdout
    alarm = getattr(signal, "alarm", None)
    if alarm is not None:
        signal.signal(signal.SIGALRM, signal.SIG_DFL)
    for line in stdin:
        request = json.loads(line)
        if alarm is not None:
            alarm(int(request["limit"]) + 10)
        check_file(request["path"])
        if alarm is not None:
            alarm(0)
        stdout.write(b"ok\n")
        stdout.flush()
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m anticipation.explore._h5_preflight FILE``: exit 0 when the reads finished."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m anticipation.explore._h5_preflight FILE", file=sys.stderr)
        return 2
    check_file(args[0])
    return 0


if __name__ == "__main__":
    sys.exit(main())
