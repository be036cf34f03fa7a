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

The executors and :func:`open_executor` live in ``experiments/_executors.py``, the Dask
connection and :func:`scheduler_address` in ``experiments/_dask.py``; their public names are
importable from here.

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

import os
import threading
from collections.abc import Callable
from concurrent.futures import Executor, Future
from typing import Any

from tqdm.auto import tqdm

from anticipation import device as _device
from anticipation.errors import ConfigError
from anticipation.experiments._dask import scheduler_address as scheduler_address
from anticipation.experiments._executors import (
    InProcessExecutor,
    LocalProcessPool,
    describe_executor,
    executor_slots,
    open_executor,
    usable_cpus,
)

__all__ = [
    "TASK_TORCH_THREADS",
    "InProcessExecutor",
    "LocalProcessPool",
    "describe_executor",
    "executor_slots",
    "open_executor",
    "run_map",
    "task_threads",
    "usable_cpus",
]


TASK_TORCH_THREADS = 1
"""Torch intra-op threads of every task :func:`run_map` runs (in-process, pool or Dask)."""


def task_threads() -> int:
    """Torch threads of every task: ``$ANTICIPATION_THREADS`` if set, else one.

    Raises:
        ConfigError: a malformed ``$ANTICIPATION_THREADS``.
    """
    if os.environ.get(_device.THREADS_ENV, "").strip():
        return _device.default_threads()
    return TASK_TORCH_THREADS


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
