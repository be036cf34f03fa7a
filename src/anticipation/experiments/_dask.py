"""A Dask cluster as the executor of a run: the scheduler's address and the connection.

``anticipation reproduce --scheduler tcp://HOST:PORT`` runs its independent tasks on the Dask
cluster behind that scheduler (:func:`anticipation.experiments.sweep.open_executor`; every
worker needs the same ``anticipation`` installed). :func:`scheduler_address` is public in
:mod:`anticipation.experiments.sweep`.
"""

from __future__ import annotations

import contextlib
import re
from collections.abc import Iterator
from concurrent.futures import Executor

from anticipation.errors import ConfigError

__all__ = ["scheduler_address"]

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
