"""Batches of entries encoded where they were computed: the worker's share of bookkeeping.

Every computed point costs the sweep's process more than receiving it: its journal
record (:func:`rotorstab.sweep.records.encode_entry`, ~20 µs), its point-cache key (a
SHA-256 of its canonical JSON, ~15 µs) and cache blob (marshal, ~5 µs). Done there,
they are serial work for one process that the workers wait on: at 10⁴ points about
0.4 s of a 2-worker sweep's points stage. :func:`evaluate_packed` does them in the
worker, beside the point itself, and returns a :class:`Packed` batch: the entries (a
list, so that every consumer still works) carrying their encodings, which
:meth:`~rotorstab.sweep.journal.Journal.append` and
:func:`~rotorstab.sweep.cache.cached_batches` use as they are.

The bytes are those the sweep's process would have made: the same functions of the
same entries (the journal and the cache read back equal values; tested).
"""

from __future__ import annotations

from typing import Any

from rotorstab.sweep.batch import evaluate_items
from rotorstab.sweep.cache import encoded_entry, point_key
from rotorstab.sweep.records import encode_entry
from rotorstab.sweep.store import worker_died

__all__ = ["Packed", "evaluate_packed"]


class Packed(list):
    """Journal entries (a list of dicts) with their encodings, made where computed.

    Attributes
    ----------
    records : list of bytes
        Each entry's journal record, in order.
    cache : list of (bytes, bytes), or None
        ``(key, blob)`` of each entry to store in the point cache (the rows standing
        in for a killed worker left out); None when the sweep has no cache.
    """

    records: list[bytes]
    cache: list[tuple[bytes, bytes]] | None


def evaluate_packed(
    items: list[tuple[int, dict[str, Any]]],
    method: str,
    tol: float,
    options: dict[str, Any],
    full_mbc: bool,
    cache_prefix: bytes | None = None,
    refined: bool = False,
) -> Packed:
    """:func:`~rotorstab.sweep.batch.evaluate_items`, its entries encoded.

    Parameters
    ----------
    items, method, tol, options, full_mbc
        As for :func:`~rotorstab.sweep.batch.evaluate_items`.
    cache_prefix : bytes, optional
        The point cache's key prefix (:attr:`~rotorstab.sweep.cache.PointCache.prefix`):
        the keys and blobs are made too. None: no cache.
    refined : bool
        Mark the entries as refinement points (``"refined": true``) before encoding.

    Returns
    -------
    Packed
        The entries, in the order of ``items``.
    """
    batch = Packed(evaluate_items(items, method, tol, options, full_mbc))
    if refined:
        for entry in batch:
            entry["refined"] = True
    batch.records = [encode_entry(entry) for entry in batch]
    batch.cache = None
    if cache_prefix is not None:
        points = dict(items)
        batch.cache = [
            (point_key(cache_prefix, points[entry["index"]]), encoded_entry(entry))
            for entry in batch
            if not worker_died(entry["row"])
        ]
    return batch
