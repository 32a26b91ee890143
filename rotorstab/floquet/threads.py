"""One BLAS thread while transition matrices are computed, for every BLAS loaded.

Floquet problems are small dense matrices (tens to a few hundred rows): a second BLAS
thread only adds synchronisation, and on a busy 2-core machine it made a 140×140
solve 50 times slower (measured: 9.7 ms against 0.19 ms). Sweeps get their
parallelism from worker processes instead.

numpy and scipy each ship an OpenBLAS of their own, and threadpoolctl limits only the
libraries loaded when its controller is made. scipy.linalg (~0.3 s to import, with
the numpy submodules scipy's array-API layer pulls in) is not imported for the limit:
the batched single-blade path never calls it. A block entered once scipy.linalg is
loaded limits both; code that imports scipy (its linalg, or a module that loads it)
inside a block calls :func:`limit_late_blas` after the import (or takes the module
from :func:`scipy_linalg`), which limits the newly loaded BLAS for the rest of the
block; a nested block's entry does the same.
"""

from __future__ import annotations

import contextlib
import sys
import threading
from collections.abc import Iterator
from functools import lru_cache
from types import ModuleType

from threadpoolctl import ThreadpoolController

__all__ = ["limit_late_blas", "scipy_linalg", "single_threaded_blas"]

_LIMITED = threading.local()


def _scipy_loaded() -> bool:
    return "scipy.linalg" in sys.modules


@lru_cache(maxsize=2)
def _controller(scipy_loaded: bool) -> ThreadpoolController:
    """A controller of the BLAS libraries loaded now (``scipy_loaded``: the cache key)."""
    return ThreadpoolController()


@contextlib.contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Run BLAS/LAPACK on one thread inside the block (re-entrant).

    Setting and restoring the limit costs about 20 µs; inside an enclosing block (a
    sweep worker's batch, a timing loop) nested blocks cost nothing.
    """
    if getattr(_LIMITED, "depth", 0):
        limit_late_blas()
        _LIMITED.depth += 1
        try:
            yield
        finally:
            _LIMITED.depth -= 1
        return
    with contextlib.ExitStack() as limits:
        scipy_loaded = _scipy_loaded()
        limits.enter_context(_controller(scipy_loaded).limit(limits=1, user_api="blas"))
        _LIMITED.depth, _LIMITED.scipy, _LIMITED.limits = 1, scipy_loaded, limits
        try:
            yield
        finally:
            _LIMITED.depth, _LIMITED.limits = 0, None


def limit_late_blas() -> None:
    """Inside a block, hold scipy's BLAS to one thread too if it was loaded since."""
    if getattr(_LIMITED, "depth", 0) and not _LIMITED.scipy and _scipy_loaded():
        # Undone with the block's own limit, in reverse order (ExitStack).
        _LIMITED.limits.enter_context(_controller(True).limit(limits=1, user_api="blas"))
        _LIMITED.scipy = True


def scipy_linalg() -> ModuleType:
    """:mod:`scipy.linalg`, its BLAS held to one thread if imported inside a block."""
    import scipy.linalg

    limit_late_blas()
    return scipy.linalg
