"""The worker pool: batches of tasks to joblib/loky processes, results streamed back.

Every sweep stage (grid points, boundary refinement) goes through :func:`stream`, so
they share one policy:

* ``workers == 1`` runs in this process, no pool (fast start, plain tracebacks).
* ``workers >= 2`` uses ``joblib.Parallel(return_as="generator_unordered")`` with the
  loky backend; each task is a *batch* of items, so the per-task overhead (pickling,
  scheduling) is amortized over many points.
* BLAS runs single-threaded in every worker (and in-process while a stage runs): the
  matrices are small, so threads only add overhead and oversubscribe the cores — and
  a single thread makes every point's result independent of the worker count.
"""

from __future__ import annotations

import contextlib
import math
import warnings
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from joblib import Parallel, delayed, parallel_config

from rotorstab.errors import ConfigError

__all__ = [
    "batch_size",
    "batches",
    "check_workers",
    "single_blas_thread",
    "stream",
    "vector_batch_size",
]

T = TypeVar("T")
R = TypeVar("R")

#: Bounds of the batch size: large enough to amortize a task's overhead (~1 ms),
#: small enough to balance the load and journal results often.
MIN_BATCH = 1
MAX_BATCH = 64
#: Aim for this many batches per worker, so that the last batches balance the load.
BATCHES_PER_WORKER = 8


def check_workers(workers: int) -> int:
    """Validate a worker count (an integer ≥ 1)."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"workers must be an integer >= 1, got {workers!r}")
    return workers


def batch_size(num_items: int, workers: int) -> int:
    """Items per task for ``num_items`` items on ``workers`` workers."""
    target = math.ceil(num_items / (BATCHES_PER_WORKER * max(workers, 1)))
    return max(MIN_BATCH, min(MAX_BATCH, target))


def batches(items: Sequence[T], size: int) -> list[list[T]]:
    """Consecutive chunks of ``items``, each at most ``size`` long."""
    return [list(items[i : i + size]) for i in range(0, len(items), size)]


@contextlib.contextmanager
def single_blas_thread() -> Iterator[None]:
    """Limit BLAS/OpenMP to one thread while the block runs (threadpoolctl if present).

    threadpoolctl is optional (it ships with scikit-learn, not with rotorstab). Without
    it, the loky workers are still limited by the environment variables that joblib's
    ``inner_max_num_threads=1`` sets for them; only an in-process run keeps numpy's
    default threading.
    """
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        yield
        return
    with threadpool_limits(limits=1):
        yield


def _run_batch(func: Callable[..., R], batch: list[Any], args: tuple) -> list[R]:
    """Worker side: one batch, BLAS single-threaded."""
    with single_blas_thread():
        return [func(item, *args) for item in batch]


def _run_vectorized(func: Callable[..., list[R]], batch: list[Any], args: tuple) -> list[R]:
    """Worker side: one batch handed whole to a vectorized ``func``."""
    with single_blas_thread():
        return func(batch, *args)


#: Bounds of the batch size of vectorized work: a batch of 16 already amortizes most
#: of the Python overhead; beyond 256 the arrays outgrow the caches and results
#: arrive (and are journaled) too rarely.
MIN_VECTOR_BATCH = 16
MAX_VECTOR_BATCH = 256


def vector_batch_size(num_items: int, workers: int) -> int:
    """Items per task for vectorized work (about four tasks per worker, bounded)."""
    target = math.ceil(num_items / (4 * max(workers, 1)))
    return max(MIN_VECTOR_BATCH, min(MAX_VECTOR_BATCH, target))


def stream(
    func: Callable[..., R],
    items: Sequence[Any],
    args: tuple = (),
    *,
    workers: int = 1,
    size: int | None = None,
    vectorized: bool = False,
) -> Iterator[list[R]]:
    """Apply ``func(item, *args)`` to every item, yielding each batch's results.

    Parameters
    ----------
    func : callable
        A module-level function (it is pickled by reference for the workers).
    items : sequence
        The work; results of a batch keep the batch's order, batches arrive in any
        order (callers carry an index in each item to re-sort).
    args : tuple
        Extra arguments, the same for every item.
    workers : int
        1: in this process; ≥ 2: that many loky worker processes.
    size : int, optional
        Batch size (default :func:`batch_size`, or :func:`vector_batch_size` when
        ``vectorized``).
    vectorized : bool
        ``func(batch, *args)`` takes a whole batch and returns its list of results
        (the batch path of :mod:`rotorstab.sweep.batch`).

    Yields
    ------
    list
        The results of one batch.

    Notes
    -----
    Closing the generator early (or an exception such as KeyboardInterrupt while it
    waits) stops submitting work; joblib aborts the outstanding tasks.
    """
    check_workers(workers)
    if not items:
        return
    default = vector_batch_size if vectorized else batch_size
    chunks = batches(items, size or default(len(items), workers))
    runner = _run_vectorized if vectorized else _run_batch
    if workers == 1:
        for chunk in chunks:
            yield runner(func, chunk, args)
        return
    with parallel_config(backend="loky", inner_max_num_threads=1):
        parallel = Parallel(n_jobs=workers, return_as="generator_unordered")
        results = parallel(delayed(runner)(func, chunk, args) for chunk in chunks)
        try:
            yield from results
        finally:
            # Stop the remaining tasks now rather than when the generator is collected.
            close = getattr(results, "close", None)
            if close is not None:
                with warnings.catch_warnings():
                    # joblib warns that the cancelled tasks were wasted: expected here.
                    warnings.filterwarnings("ignore", message=".*have been cancelled")
                    close()
