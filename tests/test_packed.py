"""Entries encoded in the worker (rotorstab.sweep.packed): the bytes the sweep's process
would have made, in the journal and the point cache alike."""

from __future__ import annotations

import marshal
import pickle
import sqlite3

import pytest
from test_sweep_run import CASE

from rotorstab.sweep import forkpool
from rotorstab.sweep import workers as workers_module
from rotorstab.sweep.batch import evaluate_items
from rotorstab.sweep.cache import CACHE_NAME, PointCache, encoded_entry
from rotorstab.sweep.case import parse_case
from rotorstab.sweep.journal import JOURNAL_NAME
from rotorstab.sweep.lazygrid import Grid
from rotorstab.sweep.packed import Packed, evaluate_packed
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
        assert isinstance(batch, Packed) and list(batch) == plain
        assert batch.records == [encode_entry(entry) for entry in plain]
        assert batch.cache == [
            (cache.key(point), encoded_entry(entry))
            for (_, point), entry in zip(items, plain, strict=True)
        ]
    assert evaluate_packed(items, *_args(case)).cache is None  # no cache, no keys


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
