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

A grid batch also carries its :data:`SUMMARY` (what the sweep's process keeps of each
point: :meth:`~rotorstab.sweep.store.ResultStore.record_summary`), and travels back
without its entries: a worker pickles it as a :class:`Received` (records, cache rows,
summary), whose entries are decoded from the records only if someone asks for them.
Pickling 512 entries cost the worker 2 ms and the sweep's process 5 ms to unpickle,
with the GIL held, a batch (the entries are also a quarter of the bytes).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, overload

import numpy as np

from rotorstab.sweep import records
from rotorstab.sweep.batch import evaluate_items
from rotorstab.sweep.cache import encoded_entry, point_key
from rotorstab.sweep.refined import entry_distance
from rotorstab.sweep.store import entry_numbers, worker_died

__all__ = ["SUMMARY", "Packed", "Received", "evaluate_packed", "summarize"]

#: Per point of a grid batch: what :class:`~rotorstab.sweep.store.ResultStore` and
#: :class:`~rotorstab.sweep.refined.RefinedPoints` keep of its entry (max_real NaN
#: where the row has none; status as :data:`~rotorstab.sweep.store.STATUS_CODES`;
#: ``died``: a worker-died stand-in row; ``distance``: :func:`entry_distance`).
SUMMARY = np.dtype([
    ("index", "<i8"), ("max_real", "<f8"), ("status", "i1"), ("n_exponents", "<u2"),
    ("died", "?"), ("distance", "<f8"),
])  # fmt: skip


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
    #: :func:`summarize` of a grid batch; None for refined points (whose entries the
    #: refinement reads: they travel whole).
    summary: np.ndarray | None = None

    def __reduce_ex__(self, protocol: Any) -> Any:
        if self.summary is None:
            return super().__reduce_ex__(protocol)
        return Received, (self.records, self.cache, self.summary)


class Received(Sequence[dict[str, Any]]):
    """A grid batch as the sweep's process gets it from a worker (see the module notes).

    Its entries are decoded from ``records`` when read (the same values,
    :func:`~rotorstab.sweep.records.decode_entry`); the sweep itself reads only
    ``records``, ``cache`` and ``summary``, which are those of the :class:`Packed`.
    """

    def __init__(
        self,
        records: list[bytes],
        cache: list[tuple[bytes, bytes]] | None,
        summary: np.ndarray,
    ) -> None:
        self.records, self.cache, self.summary = records, cache, summary

    def __len__(self) -> int:
        return len(self.records)

    @overload
    def __getitem__(self, k: int) -> dict[str, Any]: ...

    @overload
    def __getitem__(self, k: slice) -> list[dict[str, Any]]: ...

    def __getitem__(self, k: int | slice) -> dict[str, Any] | list[dict[str, Any]]:
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(len(self)))]
        return records.decode_entry(memoryview(self.records[k])[records.FRAME.size :])


def summarize(entries: Sequence[dict[str, Any]]) -> np.ndarray:
    """The :data:`SUMMARY` of journal entries, shape (len(entries),)."""
    rows = [(entry["index"], *entry_numbers(entry), entry_distance(entry)) for entry in entries]
    return np.array(rows, dtype=SUMMARY)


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
    batch.records = [records.encode_entry(entry) for entry in batch]
    batch.summary = None if refined else summarize(batch)
    batch.cache = None
    if cache_prefix is not None:
        points = dict(items)
        batch.cache = [
            (point_key(cache_prefix, points[entry["index"]]), encoded_entry(entry))
            for entry in batch
            if not worker_died(entry["row"])
        ]
    return batch
