"""The executors of a run: this process, a pool of local processes, or a Dask cluster.

:func:`open_executor` opens the one ``anticipation reproduce`` runs with (see
:mod:`anticipation.experiments.sweep`, where its names are public, for how tasks are run on it):
``workers <= 1`` gives an :class:`InProcessExecutor`, ``workers = N > 1`` a
:class:`LocalProcessPool` of N ``spawn`` processes, and ``scheduler = "tcp://HOST:PORT"`` a Dask
cluster's ``concurrent.futures`` view (``experiments/_dask.py``); :func:`describe_executor`
names it in one line for ``results.json`` and the report, :func:`executor_slots` says how many
tasks it runs at once.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from anticipation import device as _device
from anticipation.errors import ConfigError
from anticipation.experiments._dask import _dask_executor

__all__ = [
    "InProcessExecutor",
    "LocalProcessPool",
    "describe_executor",
    "executor_slots",
    "open_executor",
    "usable_cpus",
]


def usable_cpus() -> int:
    """Number of CPU cores this process may run on (the affinity mask where there is one)."""
    return _device.usable_cpus()


class InProcessExecutor(Executor):
    """An executor that runs every task immediately in the calling process.

    It is what ``--workers 1`` (or 0) gives: no processes, no threads, tracebacks point straight
    into the task. With ``check_pickle=True`` (the default) each task's function and arguments
    are pickled first (the result is discarded), so a lambda, a closure or an unpicklable
    argument fails here with the same error a process pool or a Dask cluster would give.

    Args:
        check_pickle: pickle ``fn``, ``args`` and ``kwargs`` before running the task.
    """

    def __init__(self, check_pickle: bool = True) -> None:
        self.check_pickle = check_pickle
        self._shutdown = False
        self._lock = threading.Lock()

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        """Run ``fn(*args, **kwargs)`` now; return a finished future with its result or error."""
        with self._lock:
            if self._shutdown:
                raise RuntimeError("cannot schedule new futures after shutdown")
        future: Future = Future()
        if self.check_pickle:
            try:
                pickle.dumps((fn, args, kwargs), protocol=pickle.HIGHEST_PROTOCOL)
            except (pickle.PicklingError, TypeError, AttributeError) as exc:
                task = getattr(fn, "__wrapped__", fn)
                raise ConfigError(
                    f"task {getattr(task, '__qualname__', task)!r} cannot be sent to another "
                    f"process ({type(exc).__name__}: {exc}); executor tasks must be "
                    "module-level functions with picklable arguments"
                ) from exc
        future.set_running_or_notify_cancel()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as exc:  # the future carries it, as on any executor
            future.set_exception(exc)
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Refuse further tasks (nothing is ever pending)."""
        with self._lock:
            self._shutdown = True


def _init_worker(threads: int) -> None:
    """Process-pool initializer: limit each worker's threads to its share of the cores."""
    for name in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[name] = str(threads)
    import torch

    torch.set_num_threads(threads)


class LocalProcessPool(Executor):
    """A pool of ``workers`` local ``spawn`` processes that survives a crashed worker.

    A :class:`~concurrent.futures.ProcessPoolExecutor` whose worker dies (killed for memory, a
    segfault in native code) is broken for good; the tasks that were in it fail with
    ``BrokenProcessPool``. This pool then starts a fresh one at the next ``submit``, so that one
    experiment's crash does not fail every experiment after it. Each worker limits its BLAS and
    torch threads to ``cpu_count // workers``.

    Args:
        workers: number of processes (≥ 2).
    """

    def __init__(self, workers: int) -> None:
        self.workers = int(workers)
        self._lock = threading.Lock()
        self._pool = self._new_pool()

    def _new_pool(self) -> ProcessPoolExecutor:
        import multiprocessing

        return ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_init_worker,
            initargs=(max(1, usable_cpus() // self.workers),),
        )

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        """Submit ``fn(*args, **kwargs)`` to a worker process (restarting a broken pool)."""
        with self._lock:
            try:
                return self._pool.submit(fn, *args, **kwargs)
            except BrokenProcessPool:
                self._pool.shutdown(wait=False, cancel_futures=True)
                self._pool = self._new_pool()
                return self._pool.submit(fn, *args, **kwargs)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Shut the worker processes down (see ``ProcessPoolExecutor.shutdown``)."""
        with self._lock:
            self._pool.shutdown(wait=wait, cancel_futures=cancel_futures)

    def terminate(self) -> None:
        """Send SIGTERM to every worker process (an interrupted run: stop their tasks now).

        A worker's model training stops after its current epoch and checkpoint (SIGTERM is its
        Ctrl-C, ``models.training``); anything else stops at once, and what it was writing
        stays a temporary file, removed by the next run. ``shutdown`` then reaps the workers.
        """
        with self._lock:
            processes = getattr(self._pool, "_processes", None) or {}  # private, pid -> Process
            for process in list(processes.values()):
                if process.is_alive():
                    process.terminate()


@contextlib.contextmanager
def open_executor(
    workers: int | None = None,
    scheduler: str | None = None,
    *,
    check_pickle: bool = True,
    connect_timeout: float = 20.0,
) -> Iterator[Executor]:
    """Open the executor of a run and shut it down (cancelling pending tasks) on exit.

    Args:
        workers: number of local worker processes; ``None`` means one per usable core
            (:func:`usable_cpus`); 0 or 1 runs tasks in this process.
        scheduler: address of a Dask scheduler, ``tcp://HOST:PORT`` or ``HOST:PORT``
            (:func:`scheduler_address`); excludes ``workers``.
        check_pickle: for the in-process executor, see :class:`InProcessExecutor`.
        connect_timeout: seconds to wait for the Dask scheduler to answer.

    Yields:
        The executor. On Ctrl-C (or any error) pending tasks are cancelled before the
        exception propagates.

    Raises:
        ConfigError: ``workers`` negative, both options given, or a malformed address.
    """
    if scheduler is not None and workers not in (None, 0, 1):
        raise ConfigError(
            f"--workers {workers} and --scheduler {scheduler!r} exclude each other; "
            "give one of them"
        )
    if scheduler is not None:
        with _dask_executor(scheduler, connect_timeout) as executor:
            yield executor
        return
    if workers is None:
        workers = usable_cpus()
    if int(workers) != workers or workers < 0:
        raise ConfigError(f"--workers must be an integer >= 0; got {workers!r}")
    workers = int(workers)
    if workers <= 1:
        executor: Executor = InProcessExecutor(check_pickle=check_pickle)
    else:
        executor = LocalProcessPool(workers)
    try:
        yield executor
    except BaseException as exc:
        if isinstance(exc, KeyboardInterrupt) and isinstance(executor, LocalProcessPool):
            executor.terminate()  # Ctrl-C or SIGTERM: do not wait for a training to finish
        executor.shutdown(wait=True, cancel_futures=True)
        raise
    executor.shutdown(wait=True)


def describe_executor(executor: Executor | None) -> str:
    """One line naming the executor, for ``results.json`` and the report."""
    if executor is None or isinstance(executor, InProcessExecutor):
        return "in-process"
    if isinstance(executor, LocalProcessPool):
        return f"local process pool, {executor.workers} workers"
    if isinstance(executor, ProcessPoolExecutor):
        return f"local process pool, {executor._max_workers} workers"
    client = getattr(executor, "_client", None)
    if client is not None:
        address = getattr(client.scheduler, "address", "?")
        try:
            n = len(client.scheduler_info(n_workers=-1).get("workers", {}))
        except Exception:  # description only
            n = "?"
        return f"dask cluster at {address}, {n} workers"
    return type(executor).__name__


def executor_slots(executor: Executor | None) -> int:
    """How many tasks ``executor`` runs at once (1 in this process; the threads of a cluster)."""
    if executor is None or isinstance(executor, InProcessExecutor):
        return 1
    if isinstance(executor, LocalProcessPool):
        return executor.workers
    if isinstance(executor, ProcessPoolExecutor):
        return int(executor._max_workers)
    client = getattr(executor, "_client", None)
    if client is not None:
        try:
            return max(1, sum(client.nthreads().values()))
        except Exception:  # a cluster that does not answer: one at a time
            return 1
    return 1
