"""Independent runs on one ``concurrent.futures.Executor``: this process, local processes, Dask.

The papers' experiments contain many runs that do not depend on each other: P2's six
training-run combinations and the 100 goal-directed trials per method (P2 §3.2, Table 1), P1's
q and search-depth sweeps (P1 §4), the P3 trials. They all go through one interface, an
:class:`concurrent.futures.Executor`, chosen once per ``anticipation reproduce`` run:

* ``workers <= 1``: :class:`InProcessExecutor`, which runs each task at once in this process
  (and by default checks that the task could be pickled, so code that works here also works on
  a pool or a cluster);
* ``workers = N > 1``: :class:`LocalProcessPool`, a
  :class:`~concurrent.futures.ProcessPoolExecutor` of N ``spawn`` processes that restarts
  itself after a crashed worker;
* ``scheduler = "tcp://HOST:PORT"``: a Dask cluster, ``distributed.Client(addr).get_executor()``
  (every worker needs the same ``anticipation`` installed).

Results do not depend on the executor: a task's randomness comes from a seed passed in with its
arguments (:func:`anticipation.experiments.base.derive_seed`, ``RunContext.seed_for``), never
from the order in which tasks start or finish, and :func:`run_map` returns results in input
order. Every task also runs with the same number of torch intra-op threads
(:data:`TASK_TORCH_THREADS`, one, unless ``--threads`` set ``$ANTICIPATION_THREADS``), wherever
it runs: torch's parallel reductions round differently with different thread counts, and a
training run of thousands of epochs turns a last-bit difference into a visibly different model.

The device and thread choice of the command (:func:`anticipation.device.configure`: the
environment variables ``ANTICIPATION_DEVICE`` and ``ANTICIPATION_THREADS``) travels with every
task: local ``spawn`` workers inherit the environment, and each task also carries the entries
and sets them while it runs (a Dask worker on another machine has its own environment), so
``reproduce --device cuda`` reaches the training code of every experiment.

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
import re
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from tqdm.auto import tqdm

from anticipation import device as _device
from anticipation.errors import ConfigError

__all__ = [
    "TASK_TORCH_THREADS",
    "InProcessExecutor",
    "LocalProcessPool",
    "describe_executor",
    "open_executor",
    "run_map",
    "task_threads",
    "usable_cpus",
]


TASK_TORCH_THREADS = 1
"""Torch intra-op threads of every task :func:`run_map` runs (in-process, pool or Dask)."""


def usable_cpus() -> int:
    """Number of CPU cores this process may run on (the affinity mask where there is one)."""
    return _device.usable_cpus()


def task_threads() -> int:
    """Torch threads of every task: ``$ANTICIPATION_THREADS`` if set, else one.

    Raises:
        ConfigError: a malformed ``$ANTICIPATION_THREADS``.
    """
    if os.environ.get(_device.THREADS_ENV, "").strip():
        return _device.default_threads()
    return TASK_TORCH_THREADS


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


class _PinnedTask:
    """``fn`` run with fixed torch threads and device settings (picklable if ``fn`` is).

    Args:
        fn: the task.
        threads: torch intra-op threads during the task (``None``: left alone).
        restore: set the previous thread count and environment again afterwards (only where
            one task runs at a time in the process, i.e. in-process; on Dask's threaded
            workers a restore could race with a concurrent task, so the setting stays).
        env: environment entries set during the task (the ``ANTICIPATION_DEVICE`` and
            ``ANTICIPATION_THREADS`` of the submitting process, :func:`anticipation.device.
            environment`).
    """

    def __init__(
        self,
        fn: Callable[..., Any],
        threads: int | None,
        restore: bool,
        env: dict[str, str] | None = None,
    ) -> None:
        self.__wrapped__ = fn
        self.threads = threads
        self.restore = restore
        self.env = dict(env or {})

    def __call__(self, *args: Any) -> Any:
        import torch

        before = torch.get_num_threads()
        saved = {k: os.environ.get(k) for k in self.env}
        os.environ.update(self.env)
        if self.threads is not None and before != self.threads:
            torch.set_num_threads(self.threads)
        try:
            return self.__wrapped__(*args)
        finally:
            if self.restore:
                if torch.get_num_threads() != before:
                    torch.set_num_threads(before)
                for k, v in saved.items():
                    if v is None:
                        os.environ.pop(k, None)
                    else:
                        os.environ[k] = v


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


_HOST_PORT = re.compile(r"(?:\[[0-9A-Fa-f:.]+\]|[^\s/:\[\]]+):(\d{1,5})")


def scheduler_address(address: str) -> str:
    """A Dask scheduler address as Dask reads it: ``HOST:PORT`` means ``tcp://HOST:PORT``.

    Dask's ``Client("10.0.0.5:8786")`` takes the default protocol (tcp); so does
    ``--scheduler``. An address with a protocol (``tcp://``, ``tls://``, ...) is kept as given.

    Args:
        address: ``HOST:PORT``, ``[IPv6]:PORT`` or ``PROTOCOL://...``.

    Returns:
        The address with its protocol.

    Raises:
        ConfigError: no port, a port outside 1..65535, or not an address.
    """
    text = address.strip() if isinstance(address, str) else address
    if isinstance(text, str) and "://" in text and not text.endswith(("://", ":")):
        return text
    match = _HOST_PORT.fullmatch(text) if isinstance(text, str) else None
    if match is None or not 1 <= int(match.group(1)) <= 65535:
        raise ConfigError(
            f"--scheduler must be a Dask scheduler address HOST:PORT or tcp://HOST:PORT (port "
            f"1-65535); got {address!r}"
        )
    return f"tcp://{text}"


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
    except BaseException:
        executor.shutdown(wait=True, cancel_futures=True)
        raise
    executor.shutdown(wait=True)


@contextlib.contextmanager
def _dask_executor(address: str, connect_timeout: float) -> Iterator[Executor]:
    """Connect to the Dask scheduler at ``address`` and yield its ``concurrent.futures`` view."""
    address = scheduler_address(address)  # HOST:PORT means tcp://HOST:PORT, as in Dask
    try:
        import distributed
    except ImportError as exc:  # pragma: no cover - optional dependency
        raise ConfigError(
            "--scheduler needs the Dask extra: pip install 'anticipation[cluster]'"
        ) from exc
    try:
        client = distributed.Client(address, timeout=connect_timeout, set_as_default=False)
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


def run_map(
    executor: Executor | None,
    fn: Callable[..., Any],
    *iterables: Any,
    desc: str | None = None,
    progress: bool | None = None,
    torch_threads: int | None | str = "default",
) -> list[Any]:
    """Run ``fn`` over ``zip(*iterables)`` on ``executor`` and return the results in input order.

    Every task is submitted at once; a tqdm bar (labelled ``desc``) counts finished tasks. If
    tasks raise, the remaining ones are cancelled and the error of the first failing task *in
    input order* is raised, so the error does not depend on scheduling either. Each task runs
    with ``torch_threads`` torch intra-op threads on any executor (in this process the previous
    setting is restored after each task), and with this process's device and thread
    environment (:func:`anticipation.device.environment`).

    Args:
        executor: any ``concurrent.futures.Executor``; ``None`` runs in this process.
        fn: a module-level function (it may be pickled to another process or machine).
        *iterables: one iterable per positional argument of ``fn``, as for :func:`map`.
        desc: label of the progress bar; without it no bar is shown.
        progress: ``None`` shows the bar only on a terminal, ``False`` never, ``True`` always.
        torch_threads: torch intra-op threads per task; ``"default"`` is :func:`task_threads`
            (one, or ``--threads``); ``None`` leaves the setting alone.

    Returns:
        ``[fn(*args) for args in zip(*iterables)]``.
    """
    arg_tuples = list(zip(*iterables, strict=False))
    if executor is None:
        executor = InProcessExecutor(check_pickle=False)
    if torch_threads == "default":
        torch_threads = task_threads()
    if torch_threads is not None:
        if (
            isinstance(torch_threads, (str, bool))
            or int(torch_threads) != torch_threads
            or torch_threads < 1
        ):
            raise ConfigError(
                f"run_map: torch_threads {torch_threads!r}; allowed: an integer >= 1, "
                "'default' or None"
            )
        torch_threads = int(torch_threads)
    env = _device.environment()
    if torch_threads is not None or env:
        fn = _PinnedTask(
            fn, torch_threads, restore=isinstance(executor, InProcessExecutor), env=env
        )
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
