"""Where a sweep's worker pool runs: local processes or a dask.distributed cluster.

:func:`backend_session` is what a backend needs while a sweep runs (a dask Client,
connected to a scheduler or to a LocalCluster it starts); :func:`check_backend`
validates a name and its scheduler address.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

from rotorstab.errors import ConfigError

__all__ = ["BACKENDS", "backend_session", "check_backend", "require_distributed"]

#: The pools :func:`stream` can use.
BACKENDS = ("loky", "dask")


def check_backend(backend: str, scheduler: str | None = None) -> str:
    """Validate a backend name (and that ``scheduler`` goes with ``dask`` only)."""
    if backend not in BACKENDS:
        raise ConfigError(f"unknown backend {backend!r}; valid backends: {', '.join(BACKENDS)}")
    if scheduler is not None and backend != "dask":
        raise ConfigError("a scheduler address needs the dask backend (--backend dask)")
    return backend


def require_distributed() -> Any:
    """The ``distributed`` module, or a ConfigError saying how to install it."""
    try:
        import distributed
    except ImportError:
        raise ConfigError(
            "the dask backend needs dask.distributed, which is not installed; install it"
            " with: pip install 'rotorstab[dask]'"
        ) from None
    return distributed


@contextlib.contextmanager
def backend_session(
    backend: str, workers: int, scheduler: str | None = None
) -> Iterator[Any | None]:
    """What a backend needs while a sweep runs: for ``dask``, a distributed Client.

    Parameters
    ----------
    backend : str
        ``"loky"`` (nothing to start) or ``"dask"``.
    workers : int
        Worker processes of the LocalCluster started when no ``scheduler`` is given.
    scheduler : str, optional
        Address of a running dask scheduler (``tcp://host:8786``).

    Yields
    ------
    distributed.Client or None
        The client, set as dask's default while the block runs (joblib's dask backend
        uses it); closed, with its LocalCluster, afterwards.
    """
    check_backend(backend, scheduler)
    if backend == "loky":
        yield None
        return
    distributed = require_distributed()
    with contextlib.ExitStack() as stack:
        if scheduler is None:
            cluster = stack.enter_context(
                distributed.LocalCluster(
                    n_workers=workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                )
            )
            address = cluster
        else:
            address = scheduler
        try:
            client = stack.enter_context(distributed.Client(address))
        except OSError as exc:  # unreachable scheduler (distributed raises OSError)
            raise ConfigError(f"cannot connect to the dask scheduler {scheduler}: {exc}") from None
        yield client


def _has_dask_client() -> bool:
    try:
        require_distributed().get_client()
    except ValueError:
        return False
    return True
