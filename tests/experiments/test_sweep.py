"""Sweeps on one executor interface: in-process, local processes, a Dask cluster on loopback."""

from __future__ import annotations

import os
from concurrent.futures.process import BrokenProcessPool

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from anticipation.errors import ConfigError
from anticipation.experiments.base import RunContext, derive_seed
from anticipation.experiments.sweep import (
    InProcessExecutor,
    LocalProcessPool,
    describe_executor,
    open_executor,
    run_map,
)

# ----------------------------------------------------------------------------- sweep tasks
# Module-level so that they can be pickled to worker processes and Dask workers.


def noisy_fit(q: int, seed: int) -> dict:
    """A miniature training run: fit a q-parameter linear model to noisy data (numpy + torch)."""
    import torch  # here, so that process-pool workers of the numpy-only sweep skip it

    rng = np.random.default_rng(seed)
    x = rng.normal(size=(64, q))
    y = x @ rng.normal(size=q) + 0.1 * rng.normal(size=64)
    gen = torch.Generator().manual_seed(int(rng.integers(2**31)))
    w = torch.zeros(q, dtype=torch.float64, requires_grad=True)
    xt, yt = torch.as_tensor(x), torch.as_tensor(y)
    noise = torch.randn(q, generator=gen, dtype=torch.float64) * 1e-3
    opt = torch.optim.SGD([w], lr=0.05)
    for _ in range(50):
        opt.zero_grad()
        loss = ((xt @ (w + noise) - yt) ** 2).mean()
        loss.backward()
        opt.step()
    return {"q": q, "loss": float(loss.detach()), "w": w.detach().numpy().tolist()}


def lstsq_fit(q: int, seed: int) -> dict:
    """The numpy-only twin of :func:`noisy_fit` (cheap to start in fresh worker processes)."""
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(64, q))
    y = x @ rng.normal(size=q) + 0.1 * rng.normal(size=64)
    w, residual, *_ = np.linalg.lstsq(x, y, rcond=None)
    return {"q": q, "residual": residual.tolist(), "w": w.tolist()}


def torch_threads_seen(_: int) -> int:
    import torch

    return torch.get_num_threads()


def crash(_: int) -> None:
    os._exit(3)  # a worker killed from inside (as by the OOM killer or a segfault)


def fail_on_odd(x: int) -> int:
    if x % 2:
        raise ValueError(f"odd input {x}")
    return x


def _sweep_args(seed: int = 3) -> tuple[list[int], list[int]]:
    qs = [1, 2, 3, 5, 8, 13]
    return qs, [derive_seed(seed, "test.sweep", q) for q in qs]


@pytest.fixture(scope="module")
def reference() -> list[dict]:
    """The sweep run in this process, one task after the other."""
    qs, seeds = _sweep_args()
    return run_map(None, noisy_fit, qs, seeds)


# ------------------------------------------------------------------------------ seeds


@settings(max_examples=50, deadline=None)
@given(
    seed=st.integers(0, 2**32),
    keys=st.lists(st.tuples(st.text(max_size=5), st.integers(0, 100)), min_size=1, max_size=8),
)
def test_derived_seeds_depend_on_key_not_on_order(seed, keys):
    forward = {k: derive_seed(seed, *k) for k in keys}
    backward = {k: derive_seed(seed, *k) for k in reversed(keys)}
    assert forward == backward
    assert all(0 <= s < 2**63 for s in forward.values())
    assert len(set(forward.values())) == len(set(keys))  # 63-bit hashes: no collisions here


def test_derived_seed_changes_with_the_run_seed_and_the_key():
    assert derive_seed(0, "p2.table1", 1) != derive_seed(1, "p2.table1", 1)
    assert derive_seed(0, "p2.table1", 1) != derive_seed(0, "p2.table1", 2)
    assert derive_seed(0, "a", 1) != derive_seed(0, ["a", 1])  # structure is part of the key
    ctx = RunContext(out_dir="unused", seed=7)
    assert ctx.seed_for("x", 2) == derive_seed(7, "x", 2)


# ------------------------------------------------------------------------ in-process


def test_in_process_executor_runs_now_and_keeps_errors_in_futures():
    ex = InProcessExecutor()
    assert ex.submit(pow, 2, 10).result() == 1024
    failed = ex.submit(fail_on_odd, 3)
    assert failed.done()
    with pytest.raises(ValueError, match="odd input 3"):
        failed.result()
    ex.shutdown()
    with pytest.raises(RuntimeError, match="after shutdown"):
        ex.submit(pow, 2, 2)


def test_in_process_executor_refuses_what_a_pool_could_not_pickle():
    with pytest.raises(ConfigError, match="module-level functions with picklable arguments"):
        InProcessExecutor().submit(lambda x: x, 1)
    with pytest.raises(ConfigError, match="cannot be sent to another process"):
        InProcessExecutor().submit(fail_on_odd, (i for i in range(3)))  # a generator argument
    assert InProcessExecutor(check_pickle=False).submit(lambda x: x + 1, 1).result() == 2


def test_run_map_keeps_input_order_and_raises_the_first_failure_in_input_order():
    assert run_map(None, pow, [2, 3, 4], [2, 2, 2]) == [4, 9, 16]
    assert run_map(InProcessExecutor(), fail_on_odd, []) == []
    with pytest.raises(ValueError, match="odd input 1"):
        run_map(InProcessExecutor(), fail_on_odd, [0, 2, 1, 3, 5])


def test_tasks_run_with_one_torch_thread_and_the_caller_keeps_its_setting():
    import torch

    before = torch.get_num_threads()
    assert run_map(InProcessExecutor(), torch_threads_seen, [0, 1]) == [1, 1]
    assert run_map(None, torch_threads_seen, [0], torch_threads=None) == [before]
    assert torch.get_num_threads() == before
    with pytest.raises(ConfigError, match=r"run_map: torch_threads 0; allowed: an integer >= 1"):
        run_map(None, torch_threads_seen, [0], torch_threads=0)


def device_settings_seen(_: int) -> tuple:
    """What a task sees of the command's ``--device``/``--threads`` (module-level: picklable)."""
    import torch

    from anticipation.device import DEVICE_ENV, THREADS_ENV, default_device

    return (
        os.environ.get(DEVICE_ENV),
        os.environ.get(THREADS_ENV),
        torch.get_num_threads(),
        str(default_device()),
    )


def test_threads_and_device_of_the_command_reach_every_task_and_are_restored(monkeypatch):
    import torch

    from anticipation.device import DEVICE_ENV, THREADS_ENV

    before = torch.get_num_threads()
    monkeypatch.setenv(DEVICE_ENV, "cpu")
    monkeypatch.setenv(THREADS_ENV, "2")
    assert run_map(InProcessExecutor(), device_settings_seen, [0]) == [("cpu", "2", 2, "cpu")]
    assert torch.get_num_threads() == before
    # an explicit count wins over the environment's
    assert run_map(None, device_settings_seen, [0], torch_threads=1)[0][2] == 1
    monkeypatch.setenv(THREADS_ENV, "many")
    with pytest.raises(ConfigError, match=r"\$ANTICIPATION_THREADS: threads 'many'; allowed"):
        run_map(None, device_settings_seen, [0])


def test_the_device_environment_travels_with_a_task_to_a_worker_that_lacks_it(monkeypatch):
    # A Dask worker on another machine has its own environment: the task carries the entries.
    import pickle

    from anticipation.device import DEVICE_ENV, THREADS_ENV
    from anticipation.experiments.sweep import _PinnedTask

    task = pickle.loads(
        pickle.dumps(_PinnedTask(device_settings_seen, 1, True, {DEVICE_ENV: "cpu"}))
    )
    for name in (DEVICE_ENV, THREADS_ENV):
        monkeypatch.setenv(name, "")  # recorded: restored when the test ends
        monkeypatch.delenv(name)
    assert task(0)[0] == "cpu"
    assert DEVICE_ENV not in os.environ  # restored in-process


def test_context_map_uses_the_context_executor(tmp_path, reference):
    qs, seeds = _sweep_args()
    with open_executor(workers=1) as ex:
        ctx = RunContext(out_dir=tmp_path, executor=ex, progress=False)
        assert isinstance(ex, InProcessExecutor)
        assert ctx.map(noisy_fit, qs, seeds, desc="q sweep") == reference


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"workers": -1}, "--workers must be an integer >= 0; got -1"),
        ({"workers": 1.5}, "--workers must be an integer >= 0; got 1.5"),
        ({"workers": 4, "scheduler": "tcp://127.0.0.1:8786"}, "exclude each other"),
        ({"scheduler": "127.0.0.1"}, "--scheduler must be a Dask scheduler address HOST:PORT"),
        ({"scheduler": "host:70000"}, "port 1-65535"),
    ],
)
def test_open_executor_rejects_bad_options(kwargs, message):
    with pytest.raises(ConfigError, match=message), open_executor(**kwargs):
        pass


def test_unreachable_scheduler_is_a_clear_error():
    pytest.importorskip("distributed")
    # Port 9 (discard) on loopback: nothing listens there.
    with (
        pytest.raises(ConfigError, match="cannot reach the Dask scheduler"),
        open_executor(scheduler="tcp://127.0.0.1:9", connect_timeout=1.0),
    ):
        pass


# ---------------------------------------------------------------------- process pool


def test_process_pool_gives_the_same_results():
    qs, seeds = _sweep_args()
    reference = [lstsq_fit(q, s) for q, s in zip(qs, seeds, strict=True)]
    with open_executor(workers=2) as ex:
        assert isinstance(ex, LocalProcessPool)
        assert describe_executor(ex) == "local process pool, 2 workers"
        # Reversed submission order: results depend on seeds, not on who ran first.
        backwards = run_map(ex, lstsq_fit, qs[::-1], seeds[::-1])
        forwards = run_map(ex, lstsq_fit, qs, seeds)
        with pytest.raises(ValueError, match="odd input 1"):
            run_map(ex, fail_on_odd, [0, 1, 2, 3])
        threads = run_map(ex, torch_threads_seen, [0, 1, 2])
        with pytest.raises(BrokenProcessPool):
            run_map(ex, crash, [0])
        after_crash = run_map(ex, lstsq_fit, qs[:2], seeds[:2])  # a fresh pool takes over
    assert threads == [1, 1, 1]
    assert after_crash == reference[:2]
    assert forwards == reference  # float == is exact: bit-identical results
    assert backwards[::-1] == reference


# ------------------------------------------------------------------------- Dask cluster


@pytest.fixture(scope="module")
def dask_cluster():
    import torch

    distributed = pytest.importorskip("distributed")
    threads = torch.get_num_threads()  # workers are threads of this process: restore after
    cluster = distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=False,
        host="127.0.0.1",
        protocol="tcp",
        dashboard_address=None,
    )
    try:
        yield cluster
    finally:
        cluster.close()
        torch.set_num_threads(threads)


def test_dask_cluster_on_loopback_gives_the_same_results(dask_cluster, reference):
    address = dask_cluster.scheduler_address
    assert address.startswith("tcp://127.0.0.1:")
    qs, seeds = _sweep_args()
    with open_executor(scheduler=address) as ex:
        assert describe_executor(ex).startswith(f"dask cluster at {address}, 2 workers")
        results = run_map(ex, noisy_fit, qs, seeds, desc="dask sweep", progress=False)
        again = run_map(ex, noisy_fit, qs, seeds)  # pure=False: every task runs again
        with pytest.raises(ValueError, match="odd input 1"):
            run_map(ex, fail_on_odd, [0, 1, 2, 3])
        assert run_map(ex, torch_threads_seen, [0, 1]) == [1, 1]
    assert results == reference  # float == is exact: bit-identical results
    assert again == reference
