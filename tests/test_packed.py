"""Entries encoded in the worker (rotorstab.sweep.packed): the bytes the sweep's process
would have made, in the journal and the point cache alike."""

from __future__ import annotations

import marshal
import pickle
import sqlite3

import numpy as np
import pytest
from test_sweep_run import CASE

from rotorstab.sweep import forkpool
from rotorstab.sweep import workers as workers_module
from rotorstab.sweep.batch import evaluate_items
from rotorstab.sweep.cache import CACHE_NAME, PointCache, encoded_entry
from rotorstab.sweep.case import parse_case
from rotorstab.sweep.journal import JOURNAL_NAME
from rotorstab.sweep.lazygrid import Grid
from rotorstab.sweep.packed import Packed, Received, evaluate_packed, summarize
from rotorstab.sweep.records import encode_entry, record_spans
from rotorstab.sweep.runner import run_sweep


@pytest.fixture(scope="module")
def case():
    return parse_case(CASE, "packed.yaml")


def _args(case):
    return case.method, case.tol, dict(case.options), case.full_mbc


@pytest.mark.parametrize("refined", [False, True])
def test_a_packed_batch_carries_the_bytes_made_from_its_entries(case, tmp_path, refined):
    grid = Grid(case)
    items = [(i, grid[i]) for i in range(0, 40, 3)]
    with PointCache(tmp_path / "c.sqlite", *_args(case)) as cache:
        batch = evaluate_packed(items, *_args(case), cache.prefix, refined)
        batch = pickle.loads(pickle.dumps(batch))  # as it comes back from a worker
        plain = evaluate_items(items, *_args(case))
        if refined:
            for entry in plain:
                entry["refined"] = True
        # A grid batch comes back without its entries (decoded from its records).
        assert isinstance(batch, Received if not refined else Packed)
        assert list(batch) == plain and len(batch) == len(plain)
        assert batch.records == [encode_entry(entry) for entry in plain]
        assert batch.cache == [
            (cache.key(point), encoded_entry(entry))
            for (_, point), entry in zip(items, plain, strict=True)
        ]
    assert evaluate_packed(items, *_args(case)).cache is None  # no cache, no keys


def test_a_grid_batch_s_summary_records_what_its_entries_do(case, tmp_path):
    # The store and the refinement's view after record_summary, against the same
    # entries recorded one by one: a failed row, a worker-died row, a point recorded
    # before (kept) and one whose earlier row was a worker-died stand-in (replaced).
    from rotorstab.sweep.refined import RefinedPoints
    from rotorstab.sweep.runner import _dead_entry, _record
    from rotorstab.sweep.store import ResultStore

    grid = Grid(case)
    entries = evaluate_items([(i, grid[i]) for i in range(12)], *_args(case))
    entries[3]["row"] = {**entries[3]["row"], "status": "failed", "max_real_exponent": None}
    entries[5] = _dead_entry((5, grid[5]), "worker died: test", method=case.method)
    dead = _dead_entry((7, grid[7]), "worker died: earlier", method=case.method)
    stores = []
    for by_summary in (False, True):
        store = ResultStore(tmp_path / f"{by_summary}.bin", grid, case.swept())
        view = RefinedPoints(len(grid))
        store.record(entries[2], 1)  # journaled before: kept
        store.record(dead, 2)  # a stand-in read back: replaced
        store.missing()
        batch = Packed(entries)
        batch.summary = summarize(entries) if by_summary else None
        _record(batch, list(range(100, 112)), store, view)
        stores.append((store, view))
    (one, one_view), (two, two_view) = stores
    for name in ("offsets", "max_real", "status", "n_exponents", "retry"):
        np.testing.assert_array_equal(getattr(two, name), getattr(one, name), err_msg=name)
    assert two.done == one.done == 12
    np.testing.assert_array_equal(two_view.grid_dist, one_view.grid_dist)
    assert one.offsets[2] == 1 and one.offsets[7] == 107  # the two rules above held


def _journal_records(folder):
    data = (folder / JOURNAL_NAME).read_bytes()
    return sorted(data[offset : offset + length] for offset, length in record_spans(data)[1:])


def _cache_rows(folder):
    with sqlite3.connect(folder / CACHE_NAME) as db:
        return sorted(db.execute("SELECT key, entry FROM points").fetchall())


def test_workers_journal_and_cache_what_one_process_does(case, tmp_path, monkeypatch):
    if not forkpool.FORK_AVAILABLE:
        pytest.skip("needs a fork start")
    one, two = tmp_path / "one", tmp_path / "two"
    run_sweep(case, one, workers=1, cache=True)
    # Every batch to the pool (none computed here), so that the workers encode them.
    monkeypatch.setattr(workers_module, "HEAD_START", False)
    monkeypatch.setattr(workers_module, "MIN_VECTOR_BATCH", 3)
    run_sweep(case, two, workers=2, cache=True)
    assert _journal_records(two) == _journal_records(one)  # in another order
    # The blobs decode to the same entries (marshal's bytes may differ in its flags).
    expected = {key: marshal.loads(blob) for key, blob in _cache_rows(one)}
    assert {key: marshal.loads(blob) for key, blob in _cache_rows(two)} == expected
    assert len(expected) > 40  # the grid and the refinement points
