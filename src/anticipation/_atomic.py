"""Atomic writes: a file or directory appears complete under its final name, or not at all.

Datasets, models, reports and checkpoints are written through these helpers so that an
interrupted run (Ctrl-C, SIGTERM, SIGKILL, a crash, a full disk) never leaves a half-written
file under a final name. What they promise:

* **Atomicity**: the data is written to a temporary ``.NAME.p<pid>-<owner>.<random>.tmp``
  beside the final path (same file system) and renamed onto it only when the writer succeeded.
  On an exception the temporary is removed and the final path is untouched.
* **Durability**: the finished file (every file of a directory) is ``fsync``-ed before the
  rename and the parent directory after it, so that after a power cut a file that was renamed
  into place is not empty (``ANTICIPATION_FSYNC=0`` switches this off, e.g. for test suites).
* **Permissions**: what is written gets the process's usual permissions (``0o666 & ~umask``
  for files, ``0o777 & ~umask`` for directories and executables), like a file opened with
  ``open(..., "w")``, so a shared model directory is readable by whoever may read its manifest.
* **Stale temporaries**: a writer killed with SIGKILL cannot clean up. The next write into the
  same directory (of any name) removes the temporaries whose owner is gone (rule:
  :func:`remove_stale_temporaries`).
* **Concurrency**: :func:`atomic_dir` swaps a directory into place under a per-final-path lock
  (:func:`file_lock`, ``.NAME.lock`` beside it while held), so several processes finishing the same
  artifact never fail with "Directory not empty"; with ``exist_ok_if_complete=True`` a
  directory that another process completed first is kept and counts as success.

:func:`sigterm_as_interrupt` turns SIGTERM (``timeout``, a batch scheduler's time limit, a
container stop) into ``KeyboardInterrupt``, so that the writers clean up after it as they do
after Ctrl-C.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import functools
import hashlib
import os
import re
import shutil
import signal
import socket
import stat
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path

try:  # POSIX; elsewhere the lock is a no-op
    import fcntl
except ImportError:  # pragma: no cover
    fcntl = None  # type: ignore[assignment]

STALE_SECONDS = 24 * 3600.0
"""Age (seconds since the last change) after which a temporary whose owner cannot be checked
(written on another machine or in another PID namespace, or by a version of this library that
did not record its owner) counts as stale. No stage of this project leaves its temporary
untouched that long; one day is a wide margin."""

_TMP = ".tmp"


# --------------------------------------------------------------------------- small helpers


def _umask() -> int:
    """The process's umask, read without changing it where the system allows.

    ``os.umask`` can only be read by setting it, which for a moment gives other threads another
    umask; Linux shows the value in ``/proc/self/status``.
    """
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@functools.cache
def _namespace_tag() -> str:
    """8 hex digits naming this machine and PID namespace (hostname + pid-namespace inode).

    Two processes with the same tag can check each other's PIDs; containers on one host that
    share a file system but not a PID namespace get different tags.
    """
    try:
        ns = os.readlink("/proc/self/ns/pid")
    except OSError:
        ns = ""
    return hashlib.sha256(f"{socket.gethostname()}\0{ns}".encode()).hexdigest()[:8]


def _tmp_prefix(final: Path) -> str:
    """Prefix of this process's temporaries for ``final``: ``.NAME.p<pid>-<namespace tag>.``."""
    return f".{final.name}.p{os.getpid()}-{_namespace_tag()}."


def _pid_alive(pid: int) -> bool:
    """Whether a process ``pid`` exists in this PID namespace (any owner)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except OSError:  # pragma: no cover - be conservative on odd systems
        return True
    return True


def _last_change(path: Path) -> float:
    """The newest mtime of ``path`` and (for a directory) its direct entries."""
    newest = path.lstat().st_mtime
    if path.is_dir() and not path.is_symlink():
        with os.scandir(path) as entries:
            for entry in entries:
                with contextlib.suppress(OSError):
                    newest = max(newest, entry.stat(follow_symlinks=False).st_mtime)
    return newest


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        with contextlib.suppress(FileNotFoundError):
            path.unlink()


_ANY_OURS = re.compile(r"^\..+\.p(\d+)-([0-9a-f]{8})\.[A-Za-z0-9_]{8}.*\.tmp$")
"""A temporary named by this module, of any final name (``.NAME.p<pid>-<tag>.<random>...tmp``)."""


def remove_stale_temporaries(final: str | os.PathLike, *, max_age: float = STALE_SECONDS) -> int:
    """Remove temporaries left in ``final``'s directory by writers that died; return how many.

    Called before every write, so a killed writer's temporary goes at the next write into the
    same directory, whatever that write's name (a cache stage whose key changed is never
    written again under its old name). The rule, chosen so that a live writer's temporary is
    never removed:

    * a temporary named by this module (``.NAME.p<pid>-<tag>.<random>...tmp``, for ``final``
      or any other name) whose ``tag`` is this machine's and PID namespace's is stale when
      process ``pid`` no longer exists (while a PID is in use, even by an unrelated process that
      reused it, the temporary is kept: a leak at worst, never a live writer's file removed);
    * such a temporary with another ``tag`` (another machine or PID namespace sharing the
      directory, whose PIDs cannot be checked) is stale when nothing in it changed for
      ``max_age`` seconds;
    * of ``final``'s own name also the unnamed ``.NAME.<random>...tmp`` of earlier versions and a
      ``.NAME.old`` left by a swap that was interrupted, by the same age (of other names they are
      left alone: such names are not certainly this module's);
    * lock files ``.NAME.lock`` are left to :func:`file_lock` (only a holder may remove one).

    Errors (a read-only directory, a file another process removes first) are ignored: cleaning
    up is a courtesy, never a reason to fail a write.
    """
    final = Path(final)
    name = re.escape(final.name)
    legacy = re.compile(rf"^\.{name}\.[A-Za-z0-9_]{{8}}(\.[A-Za-z0-9]+)?\.tmp$")
    old = f".{final.name}.old"
    removed = 0
    now = time.time()
    try:
        entries = list(os.scandir(final.parent))
    except OSError:
        return 0
    for entry in entries:
        path = Path(entry.path)
        match = _ANY_OURS.match(entry.name)
        try:
            if match is not None and match.group(2) == _namespace_tag():
                pid = int(match.group(1))
                stale = pid != os.getpid() and not _pid_alive(pid)
            elif match is not None or legacy.match(entry.name) or entry.name == old:
                stale = now - _last_change(path) > max_age
            else:
                continue
        except OSError:
            continue
        if stale:
            _remove(path)
            removed += 1
    return removed


def _durable() -> bool:
    """Whether writers fsync: yes unless the environment sets ``ANTICIPATION_FSYNC=0``.

    Each fsync costs milliseconds on a real disk; a test suite that writes thousands of small
    files and never survives a power cut may switch it off.
    """
    return os.environ.get("ANTICIPATION_FSYNC", "1").strip() != "0"


def _fsync(path: Path) -> None:
    """Flush ``path`` (a regular file) to stable storage; errors propagate (EIO, ENOSPC)."""
    if not _durable():
        return
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(path: Path) -> None:
    """Flush a directory's entries (a rename into it); silently skipped where unsupported."""
    if os.name != "posix" or not _durable():
        return
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError as exc:  # some file systems refuse fsync on directories
        if exc.errno not in (errno.EINVAL, errno.EBADF, errno.ENOTSUP):
            raise
    finally:
        os.close(fd)


def _file_mode(current: int, mask: int) -> int:
    """``0o666 & ~umask``, or ``0o777 & ~umask`` for a file that was executable."""
    return (0o777 if current & 0o100 else 0o666) & ~mask


def _finish_tree(root: Path) -> None:
    """Give every file and directory under ``root`` the umask permissions, then fsync it all."""
    mask = _umask()
    dirs = [root]
    for dirpath, dirnames, filenames in os.walk(root):
        base = Path(dirpath)
        for d in dirnames:
            if not (base / d).is_symlink():
                dirs.append(base / d)
        for f in filenames:
            path = base / f
            st = path.lstat()
            if stat.S_ISREG(st.st_mode):  # links and special files are left as they are
                os.chmod(path, _file_mode(st.st_mode, mask))
                _fsync(path)
    for d in dirs:
        os.chmod(d, 0o777 & ~mask)
        _fsync_dir(d)


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


@functools.cache
def _renameat2():  # pragma: no cover - depends on the C library
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return None
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn.restype = ctypes.c_int
    return fn


def _exchange(a: Path, b: Path) -> bool:
    """Swap ``a`` and ``b`` in one atomic step (Linux ``renameat2``); False where unsupported."""
    fn = _renameat2()
    if fn is None:
        return False
    # any failure (an old kernel, a file system without the flag) falls back to two renames,
    # which report their own errors
    return fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0


# --------------------------------------------------------------------------- locks

_held_lock = threading.local()


@contextlib.contextmanager
def file_lock(final: str | os.PathLike) -> Iterator[Path]:
    """Hold an exclusive lock on ``final`` (``fcntl.flock`` on ``.NAME.lock`` beside it).

    The lock excludes other processes and other threads; it is re-entrant within one thread
    (a stage that locks its artifact while building it can still commit it with
    :func:`atomic_dir`). The kernel releases it when the holder dies, so a killed writer never
    leaves it held. The lock file is removed on release (while still locked; a waiter that then
    finds its file unlinked opens the new one and waits again), so nothing stays behind; one
    left by a killed holder is simply reused. Yields the lock file's path.
    """
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    lock = final.with_name(f".{final.name}.lock")
    key = f"{os.getpid()}:{os.path.abspath(lock)}"  # a forked child does not inherit the hold
    held: dict[str, int] = getattr(_held_lock, "counts", None) or {}
    _held_lock.counts = held
    if held.get(key):
        held[key] += 1
        try:
            yield lock
        finally:
            held[key] -= 1
        return
    if fcntl is None:  # pragma: no cover
        yield lock
        return
    while True:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            try:
                same = os.stat(lock).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
        except BaseException:
            os.close(fd)
            raise
        if same:
            break
        os.close(fd)  # the holder before us removed this file: lock the current one
    held[key] = 1
    try:
        yield lock
    finally:
        held.pop(key, None)
        with contextlib.suppress(OSError):
            os.unlink(lock)
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)


# --------------------------------------------------------------------------- writers


@contextlib.contextmanager
def atomic_path(final: str | os.PathLike, suffix: str = "") -> Iterator[Path]:
    """Yield a temporary path beside ``final``; on success rename it onto ``final``.

    The temporary file lives in the same directory (same file system, so ``os.replace`` is
    atomic). On success it gets the umask permissions, is fsync-ed, renamed, and the directory
    is fsync-ed. On any exception (a full disk included) the temporary file is removed and
    ``final`` is left untouched. Stale temporaries in ``final``'s directory are removed first
    (:func:`remove_stale_temporaries`).

    Args:
        final: the path the finished file should have.
        suffix: suffix for the temporary name (some writers choose the format from it).
    """
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(final)
    fd, tmp = tempfile.mkstemp(prefix=_tmp_prefix(final), suffix=suffix + _TMP, dir=final.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        if tmp_path.is_file():  # mkstemp makes 0600 files; give the usual umask permissions
            os.chmod(tmp_path, _file_mode(tmp_path.stat().st_mode, _umask()))
            _fsync(tmp_path)
        os.replace(tmp_path, final)
        _fsync_dir(final.parent)
    except BaseException:
        _remove(tmp_path)
        raise


@contextlib.contextmanager
def atomic_dir(final: str | os.PathLike, *, exist_ok_if_complete: bool = False) -> Iterator[Path]:
    """Yield a temporary directory beside ``final``; on success it replaces ``final``.

    An existing ``final`` is replaced only after the new directory is complete (in one atomic
    exchange where the system supports it). The swap runs under :func:`file_lock` of ``final``,
    so concurrent writers of one directory take turns instead of failing. Every file inside
    gets the umask permissions and is fsync-ed before the swap.

    Args:
        final: the directory the finished content should have.
        exist_ok_if_complete: the caller's promise that the content is determined by the
            final name (a cache key): when ``final`` exists at commit time, another writer
            completed it, so it is kept, the new copy is discarded and the write counts as
            success. Otherwise (default) the new directory replaces the existing one.
    """
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(final)
    tmp = Path(tempfile.mkdtemp(prefix=_tmp_prefix(final), suffix=_TMP, dir=final.parent))
    try:
        yield tmp
        _finish_tree(tmp)
        with file_lock(final):
            if os.path.lexists(final):
                if exist_ok_if_complete:
                    _remove(tmp)
                    return
                if _exchange(tmp, final):
                    _fsync_dir(final.parent)
                    _remove(tmp)  # now holds the previous content
                    return
                old = final.with_name(f".{final.name}.old")
                _remove(old)
                os.replace(final, old)
                os.replace(tmp, final)
                _fsync_dir(final.parent)
                _remove(old)
            else:
                _remove(final.with_name(f".{final.name}.old"))  # a swap that was interrupted
                os.replace(tmp, final)
                _fsync_dir(final.parent)
    except BaseException:
        _remove(tmp)
        raise


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically and durably; return the path."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically and durably; return the path."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


# --------------------------------------------------------------------------- signals


def _raise_interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt(f"terminated by signal {signum}")


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Within the block, SIGTERM raises ``KeyboardInterrupt`` like Ctrl-C does.

    So a ``timeout``, a batch scheduler's time limit or a container stop runs the same cleanup
    as Ctrl-C (temporaries removed, checkpoints kept). A no-op outside the main thread (Python
    delivers signals only there) and where SIGTERM is ignored (``nohup``-style launches); the
    previous handler is restored on exit.
    """
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "SIGTERM"):
        yield
        return
    previous = signal.getsignal(signal.SIGTERM)
    if previous is signal.SIG_IGN:
        yield
        return
    signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)
