"""Independent runs on one ``concurrent.futures.Executor``: this process, local processes, Dask.

The papers' experiments contain many runs that do not depend on each other: P2's six
training-run combinations and the 100 goal-directed trials per method (P2 §3.2, Table 1), P1's
q and search-depth sweeps (P1 §4), the P3 trials. They all go through one interface, an
:class:`concurrent.futures.Executor`, chosen once per ``anticipation reproduce`` run:

* ``workers <= 1``: :class:`InProcessExecutor`, which runs each task at once in this process
  (and by default checks that the task could be pickled, so code that works here also works on
  a pool or a cluster);
* ``workers = N > 1``: a :class:`~concurrent.futures.ProcessPoolExecutor` of N ``spawn``
  processes, each with ``torch`` limited to ``cpu_count // N`` threads;
* ``scheduler = "tcp://HOST:PORT"``: a Dask cluster, ``distributed.Client(addr).get_executor()``
  (every worker needs the same ``anticipation`` installed).

Results do not depend on the executor: a task's randomness comes from a seed passed in with its
arguments (:func:`anticipation.experiments.base.derive_seed`, ``RunContext.seed_for``), never
from the order in which tasks start or finish, and :func:`run_map` returns results in input
order.

Example:
    >>> from anticipation.experiments.sweep import open_executor, run_map
    >>> with open_executor(workers=1) as ex:
    ...     run_map(ex, pow, [2, 3], [5, 2])
    [32, 9]
"""

from __future__ import annotations

import contextlib
import os
import pickle
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from typing import Any

from tqdm.auto import tqdm

from anticipation.errors import ConfigError

__all__ = [
    "InProcessExecutor",
    "describe_executor",
    "open_executor",
    "run_map",
    "usable_cpus",
]


def usable_cpus() -> int:
    """Number of CPU cores this process may run on (the affinity mask where there is one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - macOS, Windows
        return max(1, os.cpu_count() or 1)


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
                raise ConfigError(
                    f"task {getattr(fn, '__qualname__', fn)!r} cannot be sent to another "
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


def _init_worker(torch_threads: int) -> None:
    """Process-pool initializer: limit each worker's intra-op threads to its share of cores."""
    os.environ["OMP_NUM_THREADS"] = str(torch_threads)
    os.environ["MKL_NUM_THREADS"] = str(torch_threads)
    try:
        import torch
    except ImportError:  # pragma: no cover - torch is a dependency
        return
    torch.set_num_threads(torch_threads)


@contextlib.contextmanager
def open_executor(
    workers: int | None = None,
    scheduler: str | None = None,
    *,
    check_pickle: bool = True,
) -> Iterator[Executor]:
    """Open the executor of a run and shut it down (cancelling pending tasks) on exit.

    Args:
        workers: number of local worker processes; ``None`` means one per usable core
            (:func:`usable_cpus`); 0 or 1 runs tasks in this process.
        scheduler: address of a Dask scheduler, ``tcp://HOST:PORT``; excludes ``workers``.
        check_pickle: for the in-process executor, see :class:`InProcessExecutor`.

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
        with _dask_executor(scheduler) as executor:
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
        import multiprocessing

        executor = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_init_worker,
            initargs=(max(1, usable_cpus() // workers),),
        )
    try:
        yield executor
    except BaseException:
        executor.shutdown(wait=True, cancel_futures=True)
        raise
    executor.shutdown(wait=True)


@contextlib.contextmanager
def _dask_executor(address: str) -> Iterator[Executor]:
    """Connect to the Dask scheduler at ``address`` and yield its ``concurrent.futures`` view."""
    if not isinstance(address, str) or "://" not in address or address.endswith(":"):
        raise ConfigError(f"--scheduler must be an address like tcp://HOST:PORT; got {address!r}")
    try:
        import distributed
    except ImportError as exc:  # pragma: no cover - optional dependency
        raise ConfigError(
            "--scheduler needs the Dask extra: pip install 'anticipation[cluster]'"
        ) from exc
    try:
        client = distributed.Client(address, timeout="20s", set_as_default=False)
    except OSError as exc:
        raise ConfigError(
            f"cannot reach the Dask scheduler at --scheduler {address!r} ({exc}); start one "
            "with `dask scheduler` and workers with `dask worker ADDRESS`"
        ) from exc
    try:
        # pure=False: every task runs, even two with equal arguments (seeds make them equal
        # only on purpose, and the result must not depend on Dask's deduplication).
        executor = client.get_executor(pure=False)
        try:
            yield executor
        except BaseException:
            executor.shutdown(wait=False)
            raise
        executor.shutdown(wait=True)
    finally:
        client.close()


def describe_executor(executor: Executor | None) -> str:
    """One line naming the executor, for ``results.json`` and the report."""
    if executor is None or isinstance(executor, InProcessExecutor):
        return "in-process"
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


def run_map(
    executor: Executor | None,
    fn: Callable[..., Any],
    *iterables: Any,
    desc: str | None = None,
    progress: bool | None = None,
) -> list[Any]:
    """Run ``fn`` over ``zip(*iterables)`` on ``executor`` and return the results in input order.

    Every task is submitted at once; a tqdm bar (labelled ``desc``) counts finished tasks. If
    tasks raise, the remaining ones are cancelled and the error of the first failing task *in
    input order* is raised, so the error does not depend on scheduling either.

    Args:
        executor: any ``concurrent.futures.Executor``; ``None`` runs in this process.
        fn: a module-level function (it may be pickled to another process or machine).
        *iterables: one iterable per positional argument of ``fn``, as for :func:`map`.
        desc: label of the progress bar; without it no bar is shown.
        progress: ``None`` shows the bar only on a terminal, ``False`` never, ``True`` always.

    Returns:
        ``[fn(*args) for args in zip(*iterables)]``.
    """
    arg_tuples = list(zip(*iterables, strict=False))
    if executor is None:
        executor = InProcessExecutor(check_pickle=False)
    disable = True if desc is None else (None if progress is None else not progress)
    futures: list[Future] = []
    with tqdm(total=len(arg_tuples), desc=desc, disable=disable, leave=False) as bar:
        lock = threading.Lock()
        open_ = [True]

        def tick(_future: Future) -> None:
            with lock:  # callbacks come from the executor's threads
                if open_[0]:
                    bar.update(1)

        try:
            for args in arg_tuples:
                future = executor.submit(fn, *args)
                future.add_done_callback(tick)
                futures.append(future)
            return [future.result() for future in futures]
        except BaseException:
            for future in futures:
                future.cancel()
            raise
        finally:
            with lock:
                open_[0] = False
