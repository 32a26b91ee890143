"""A worker process that dies mid-sweep: its points are retried, then marked failed.

The death is real: the test hook ``ROTORSTAB_TEST_KILL_INDEX`` (see
:data:`rotorstab.sweep.batch.KILL_INDEX_VARIABLE`) makes the process that evaluates
that grid point SIGKILL itself, as the kernel's out-of-memory killer would.
"""

from __future__ import annotations

import pytest

from rotorstab.sweep import workers as workers_module
from rotorstab.sweep.batch import KILL_INDEX_VARIABLE
from rotorstab.sweep.case import parse_case
from rotorstab.sweep.journal import JOURNAL_NAME
from rotorstab.sweep.records import read_journal
from rotorstab.sweep.runner import run_sweep

# 4 x 3 = 12 points, no p-omega plane (so no boundary refinement).
CASE = """
name: deaths
parameters:
  p: {start: 1.0, stop: 1.3, num: 4}
  omega_zeta: 1.2
  mu: [0.0, 0.2, 0.4]
solver:
  method: cheb
  tol: 1.0e-8
"""
KILLED = 5


def _fresh_loky_workers() -> None:
    """Shut the reusable loky pool down, so the next one sees the current environment."""
    from joblib.externals.loky import reusable_executor

    executor = reusable_executor._executor
    if executor is not None:
        executor.shutdown(wait=True, kill_workers=True)


@pytest.mark.slow
def test_a_point_that_kills_its_worker_is_failed_and_the_sweep_completes(tmp_path, monkeypatch):
    case = parse_case(CASE, "deaths.yaml")
    reference = list(run_sweep(case, tmp_path / "ref", workers=1).points)  # before the hook

    # Batches of 2: the dead worker's batch is 4-5, the others must come back untouched.
    monkeypatch.setattr(workers_module, "MIN_VECTOR_BATCH", 2)
    monkeypatch.setattr(workers_module, "MAX_VECTOR_BATCH", 2)
    monkeypatch.setattr(workers_module, "HEAD_START", False)  # every point in a worker
    monkeypatch.setenv(KILL_INDEX_VARIABLE, str(KILLED))
    _fresh_loky_workers()
    try:
        result = run_sweep(case, tmp_path / "run", workers=2)
    finally:
        monkeypatch.delenv(KILL_INDEX_VARIABLE)
        _fresh_loky_workers()  # no later test may meet a worker that kills itself

    rows = list(result.points)
    assert len(rows) == 12 and result.counts["failed"] == 1
    dead = rows[KILLED]
    assert dead["status"] == "failed" and dead["max_real_exponent"] is None
    assert dead["reason"].startswith("worker died: ")
    assert "SIGKILL" in dead["reason"] and "again on its own" in dead["reason"]
    assert (dead["p"], dead["mu"]) == (reference[KILLED]["p"], reference[KILLED]["mu"])
    assert [r for i, r in enumerate(rows) if i != KILLED] == [
        r for i, r in enumerate(reference) if i != KILLED
    ]
    assert [e["index"] for e in result.exponents if e["index"] == KILLED] == []
    # Journaled (so an interrupted run keeps it), but a death may be the OOM killer's
    # one-off: a rerun resumes the other 11 and computes the dead point again.
    entries = read_journal(tmp_path / "run" / JOURNAL_NAME)[1:]
    assert sorted(e["index"] for e in entries) == list(range(12))
    again = run_sweep(case, tmp_path / "run", workers=1)
    assert again.resumed == 11 and again.counts["failed"] == 0
    assert list(again.points) == reference


@pytest.mark.slow
def test_without_a_stand_in_a_point_that_keeps_killing_raises(monkeypatch):
    from rotorstab.sweep.batch import evaluate_items
    from rotorstab.sweep.lazygrid import Grid

    case = parse_case(CASE, "deaths.yaml")
    grid = Grid(case)
    items = [(i, grid[i]) for i in range(len(grid))]
    args = (case.method, case.tol, {}, case.full_mbc)
    monkeypatch.setattr(workers_module, "HEAD_START", False)  # every point in a worker
    monkeypatch.setenv(KILL_INDEX_VARIABLE, str(KILLED))
    _fresh_loky_workers()
    try:
        with pytest.raises(RuntimeError, match=r"worker died: .*SIGKILL"):
            for _ in workers_module.stream(
                evaluate_items, items, args, workers=2, size=4, vectorized=True
            ):
                pass
    finally:
        monkeypatch.delenv(KILL_INDEX_VARIABLE)
        _fresh_loky_workers()
