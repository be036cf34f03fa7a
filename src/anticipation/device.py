"""Where the models compute: the torch device and the number of CPU threads (issue 17).

Two choices, made once per command and inherited by every process it starts:

* **Device** (``--device cpu|cuda|auto``): :func:`resolve_device` turns the name into a
  :class:`torch.device`; ``auto`` is ``cuda`` when torch sees a GPU, else ``cpu``. The models
  (:mod:`anticipation.models`, :mod:`anticipation.denoise`) train and predict on the device they
  are given, and fall back to :func:`default_device` when given none. That default is the
  environment variable :data:`DEVICE_ENV` (``ANTICIPATION_DEVICE``) when it is set, and the CPU
  otherwise: a library call behaves like PyTorch (CPU unless asked), while the command line,
  whose ``--device`` defaults to ``auto``, sets the variable so that ``reproduce`` reaches the
  training code of every experiment, in this process and in its worker processes, without a
  parameter threaded through every experiment module.
* **Threads** (``--threads N``): torch intra-op threads per process. :func:`default_threads` is
  :data:`THREADS_ENV` (``ANTICIPATION_THREADS``) when set, else one. One thread is the measured
  choice for this project's kernels (small batched matrix products: 1 600 per-pixel perceptrons,
  100 denoiser tiles): beside another busy process, torch's default of one thread per core
  trained a quick Eq. 1 epoch 3 × slower than one thread (issue 17;
  ``benchmarks/bench_threads.py`` measures it again). One thread is also what every task of a
  sweep runs with (:mod:`anticipation.experiments.sweep`), so a model trained by ``anticipation
  train`` is bit-identical to the one ``reproduce`` trains with the same seed. Sweep workers ×
  threads should stay within the usable cores (:func:`check_threads` says so).

Example:
    >>> resolve_device("cpu")
    device(type='cpu')
    >>> resolve_device("gpu")
    Traceback (most recent call last):
    ...
    anticipation.errors.ConfigError: --device: device 'gpu'; allowed: cpu, cuda, auto
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

from anticipation.errors import ConfigError

if TYPE_CHECKING:  # torch is imported only when a device is resolved (fast ``--help``)
    import torch

DEVICES = ("cpu", "cuda", "auto")
"""The device names ``--device`` accepts."""

DEVICE_ENV = "ANTICIPATION_DEVICE"
"""Environment variable with the default device name (set by the command line)."""

THREADS_ENV = "ANTICIPATION_THREADS"
"""Environment variable with the default number of torch threads (set by the command line)."""

DEFAULT_THREADS = 1
"""Torch intra-op threads per process when nothing else is asked (see the module docstring)."""


def usable_cpus() -> int:
    """Number of CPU cores this process may run on (the affinity mask where there is one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - macOS, Windows
        return max(1, os.cpu_count() or 1)


def _cuda_available() -> bool:
    import torch

    return bool(torch.cuda.is_available())


def resolve_device(value: Any = None, *, where: str = "--device") -> torch.device:
    """The :class:`torch.device` for a device name, a ``torch.device`` or ``None``.

    Args:
        value: ``"cpu"``, ``"cuda"`` (optionally ``"cuda:N"``), ``"auto"`` (``cuda`` when torch
            sees a GPU, else ``cpu``), a ``torch.device``, or ``None`` for
            :func:`default_device`.
        where: the option or environment variable the value came from, for the message.

    Returns:
        The device.

    Raises:
        ConfigError: an unknown name, or ``cuda`` where torch sees no GPU; the message names
            ``where``, the value and the allowed range.
    """
    import torch

    if value is None:
        return default_device()
    if isinstance(value, torch.device):
        name, index = value.type, value.index
    elif isinstance(value, str):
        name, _, idx = value.strip().lower().partition(":")
        if name not in DEVICES or (idx and (name != "cuda" or not idx.isdigit())):
            raise ConfigError(f"{where}: device {value!r}; allowed: {', '.join(DEVICES)}")
        index = int(idx) if idx else None
    else:
        raise ConfigError(f"{where}: device {value!r}; allowed: {', '.join(DEVICES)}")
    if name == "auto":
        return torch.device("cuda" if _cuda_available() else "cpu")
    if name == "cuda":
        if not _cuda_available():
            raise ConfigError(
                f"{where}: device {value!r}; allowed: cpu, auto (torch sees no CUDA GPU on this "
                "machine)"
            )
        count = torch.cuda.device_count()
        if index is not None and index >= count:
            raise ConfigError(f"{where}: device {value!r}; allowed: cuda:0..cuda:{count - 1}")
        return torch.device("cuda", index) if index is not None else torch.device("cuda")
    if name != "cpu":
        raise ConfigError(f"{where}: device {value!r}; allowed: {', '.join(DEVICES)}")
    return torch.device("cpu")


def default_device() -> torch.device:
    """The device of a model given none: ``$ANTICIPATION_DEVICE`` if set, else the CPU."""
    import torch

    value = os.environ.get(DEVICE_ENV, "").strip()
    if not value:
        return torch.device("cpu")
    return resolve_device(value, where=f"${DEVICE_ENV}")


def device_of(obj: Any) -> torch.device:
    """The device an object computes on: its ``device`` attribute, a tensor's, else the CPU.

    Used by the simulation code (:mod:`anticipation.simulate`) to create its tensors where the
    forward model's weights are, whatever kind of model it is given.
    """
    import torch

    dev = getattr(obj, "device", None)
    if isinstance(dev, torch.device):
        return dev
    if isinstance(dev, str):
        return torch.device(dev)
    return torch.device("cpu")


def parse_threads(value: Any, *, where: str = "--threads") -> int:
    """Check a thread count: an integer >= 1 (a string of digits is accepted).

    Raises:
        ConfigError: anything else, naming ``where``, the value and the allowed range.
    """
    try:
        n = int(value) if not isinstance(value, bool) else None
    except (TypeError, ValueError):
        n = None
    if n is None or n < 1 or (not isinstance(value, str) and n != value):
        raise ConfigError(f"{where}: threads {value!r}; allowed: an integer >= 1")
    return n


def default_threads() -> int:
    """Torch threads per process: ``$ANTICIPATION_THREADS`` if set, else :data:`DEFAULT_THREADS`."""
    value = os.environ.get(THREADS_ENV, "").strip()
    if not value:
        return DEFAULT_THREADS
    return parse_threads(value, where=f"${THREADS_ENV}")


def check_threads(threads: int, workers: int = 1) -> str | None:
    """A warning when ``workers`` × ``threads`` exceeds the usable cores, else ``None``.

    Oversubscribed cores make every process wait for the others' threads (the issue-17
    measurement: 3 × slower), so the command line prints this line before it starts.
    """
    cores = usable_cpus()
    if threads * max(1, workers) > cores:
        return (
            f"--threads {threads} with {max(1, workers)} worker(s) asks for "
            f"{threads * max(1, workers)} threads on {cores} usable core(s); expect the "
            "processes to slow each other down"
        )
    return None


def configure(device: Any = "auto", threads: Any = None) -> tuple[torch.device, int]:
    """Apply a command's ``--device`` and ``--threads`` to this process and its children.

    Resolves both, sets torch's intra-op threads, and writes :data:`DEVICE_ENV` and
    :data:`THREADS_ENV` so that :func:`default_device` and :func:`default_threads` (and the
    worker processes and sweep tasks, which inherit or receive the environment) agree.

    Args:
        device: a device name (see :func:`resolve_device`); ``None`` keeps the default.
        threads: threads per process; ``None`` for :func:`default_threads`.

    Returns:
        ``(device, threads)`` as resolved.
    """
    import torch

    dev = resolve_device(device, where="--device") if device is not None else default_device()
    n = parse_threads(threads) if threads is not None else default_threads()
    os.environ[DEVICE_ENV] = str(dev)
    os.environ[THREADS_ENV] = str(n)
    if torch.get_num_threads() != n:
        torch.set_num_threads(n)
    return dev, n


def environment() -> dict[str, str]:
    """The device and thread settings of this process as environment entries (for workers)."""
    return {k: os.environ[k] for k in (DEVICE_ENV, THREADS_ENV) if os.environ.get(k)}
