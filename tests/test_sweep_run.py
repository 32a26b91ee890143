"""run_sweep: worker-count independence, the journal (resume, torn lines), the lock."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rotorstab.sweep import forkpool
from rotorstab.sweep import workers as workers_module
from rotorstab.sweep.case import parse_case
from rotorstab.sweep.folder import LOCK_NAME, LockError, RunLock
from rotorstab.sweep.journal import JOURNAL_NAME, JournalError, build_identity
from rotorstab.sweep.point import PARAMETER_COLUMNS
from rotorstab.sweep.records import read_journal, record_spans, write_journal
from rotorstab.sweep.runner import POINT_COLUMNS, exponent_columns, run_sweep

# 4 x 5 x 2 = 40 points around the unstable band omega_zeta ~ p; dop853 is quick here.
CASE = """
name: small
parameters:
  p: {start: 1.0, stop: 1.3, num: 4}
  omega_zeta: {start: 0.9, stop: 1.7, num: 5}
  mu: [0.0, 0.3]
solver:
  method: cheb
  tol: 1.0e-8
"""


@pytest.fixture(scope="module")
def case():
    return parse_case(CASE, "small.yaml")


@pytest.fixture(scope="module")
def reference(case, tmp_path_factory):
    """The sweep run once in-process, the baseline every other run must equal."""
    return run_sweep(case, tmp_path_factory.mktemp("ref"), workers=1)


def journal_lines(out: Path) -> list[dict]:
    """The journal's records decoded: the header, then the entries."""
    return read_journal(out / JOURNAL_NAME)


def test_result_shape(case, reference):
    r = reference
    assert len(r.points) == 40 and [p["index"] for p in r.points] == list(range(40))
    assert all(list(p) == POINT_COLUMNS for p in r.points)
    assert sum(r.counts.values()) == 40 and r.counts["unstable"] > 0 and r.counts["ok"] > 0
    assert r.plane_axes == ("p", "omega_zeta") and r.panels == [] and r.resumed == 0
    assert len(r.exponents) == 4 * 40
    assert all(list(e) == exponent_columns(case) for e in r.exponents)
    # Every parameter, fixed ones too (docs/outputs.md).
    assert exponent_columns(case) == [
        "index", *PARAMETER_COLUMNS, "real", "imag", "modulus", "frequency",
        "damping_ratio", "mode",
    ]  # fmt: skip
    assert set(r.timings) == {"total_s", "points_s", "refine_s", "boundary_s"}
    assert not (r.out_dir / LOCK_NAME).exists()
    lines = journal_lines(r.out_dir)
    assert lines[0]["digest"] == case.digest() and len(lines) == 41 + r.refinement["added"]


@pytest.mark.parametrize("start", ["fork", "loky"])
@pytest.mark.parametrize(
    "head_start, pool_start_s",
    [(False, 0.0), (True, 0.0)],
    ids=["all-in-workers", "head-start-then-workers"],
)
def test_two_workers_give_exactly_the_same_rows(
    case, reference, tmp_path, monkeypatch, head_start, pool_start_s, start
):
    # Small batches, so that results do arrive out of order from the two workers; the
    # pool started at once, so that its workers (not only this process) compute.
    monkeypatch.setattr(workers_module, "MAX_BATCH", 3)
    monkeypatch.setattr(workers_module, "MAX_VECTOR_BATCH", 3)
    monkeypatch.setattr(workers_module, "MIN_VECTOR_BATCH", 3)
    monkeypatch.setattr(workers_module, "HEAD_START", head_start)
    monkeypatch.setattr(workers_module, "POOL_START_S", pool_start_s)
    monkeypatch.setattr(workers_module, "FORK_START_S", pool_start_s)
    _start_method(monkeypatch, start)
    seen = []
    result = run_sweep(case, tmp_path, workers=2, progress=lambda d, t: seen.append((d, t)))
    assert result.points == reference.points
    assert result.exponents == reference.exponents
    assert [(b.fixed, b.p.tolist(), b.omega_zeta.tolist()) for b in result.boundaries] == [
        (b.fixed, b.p.tolist(), b.omega_zeta.tolist()) for b in reference.boundaries
    ]
    assert seen[0] == (0, 40) and seen[-1] == (40, 40) and len(seen) > 3
    assert [d for d, _ in seen] == sorted(d for d, _ in seen)


def test_resume_after_a_kill_computes_only_the_missing_points(case, reference, tmp_path):
    out = tmp_path / "run"
    run_sweep(case, out, workers=1)
    path = out / JOURNAL_NAME
    data = path.read_bytes()
    spans = record_spans(data)
    offset, length = spans[21]
    # A kill mid-write: half the entries plus a torn (partial) record.
    path.write_bytes(data[: offset + length // 2])
    (out / LOCK_NAME).write_text("999999999\n")  # and a stale lock from the dead run

    progress = []
    result = run_sweep(case, out, workers=1, progress=lambda d, t: progress.append(d))
    assert result.resumed == 20 and progress[0] == 20 and progress[-1] == 40
    assert result.points == reference.points and result.exponents == reference.exponents
    after = journal_lines(out)  # every line parses: the torn one is gone
    added = reference.refinement["added"]  # refined points follow the grid's
    assert len(after) == 41 + added and result.refinement["computed"] == added
    appended = sorted(e["index"] for e in after[21:] if not e.get("refined"))
    assert appended == sorted(set(range(40)) - {e["index"] for e in after[1:21]})

    again = run_sweep(case, out, workers=1)  # nothing left to do
    assert again.resumed == 40 and again.points == reference.points
    assert len(journal_lines(out)) == 41 + added and again.refinement["computed"] == 0


def test_keyboard_interrupt_flushes_and_unlocks(case, reference, tmp_path):
    calls = []

    def interrupt(done, total):
        calls.append(done)
        if len(calls) == 3:  # after the second batch has been journaled
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(case, tmp_path, workers=1, progress=interrupt)
    assert not (tmp_path / LOCK_NAME).exists()
    saved = len(journal_lines(tmp_path)) - 1
    assert saved == calls[-1] and 0 < saved < 40
    result = run_sweep(case, tmp_path, workers=1)
    assert result.resumed == saved and result.points == reference.points


def test_a_journal_of_another_case_is_refused(case, tmp_path):
    run_sweep(parse_case(CASE.replace("[0.0, 0.3]", "0.0")), tmp_path, workers=1)
    before = (tmp_path / JOURNAL_NAME).read_bytes()
    with pytest.raises(JournalError, match=r"different case.*--out.*delete"):
        run_sweep(case, tmp_path, workers=1)
    assert (tmp_path / JOURNAL_NAME).read_bytes() == before
    assert not (tmp_path / LOCK_NAME).exists()


def test_a_journal_of_another_build_is_refused_not_mixed(case, tmp_path, monkeypatch):
    # A journal begun by another rotorstab (an upgrade, an edited checkout) may differ in
    # the last digits: resuming it would mix two builds' numbers in one points.csv.
    run_sweep(case, tmp_path, workers=1)
    path = tmp_path / JOURNAL_NAME
    header, *entries = read_journal(path)
    assert header["build"] == build_identity()
    write_journal(path, [header | {"build": "0" * 16}, *entries])
    before = path.read_bytes()
    with pytest.raises(JournalError, match=r"another build.*--out.*delete"):
        run_sweep(case, tmp_path, workers=1)
    assert path.read_bytes() == before
    assert run_sweep(case, tmp_path / "fresh", workers=1).resumed == 0


def test_a_damaged_journal_is_refused(case, tmp_path):
    one = parse_case(CASE.replace("[0.0, 0.3]", "0.0").replace("num: 5", "num: 2"))
    run_sweep(one, tmp_path, workers=1)
    path = tmp_path / JOURNAL_NAME
    data = path.read_bytes()
    (_, first), *_ = record_spans(data)
    path.write_bytes(data[:first] + b"garbage\n" + data[first:])
    before = path.read_bytes()
    with pytest.raises(JournalError, match=f"damaged record at byte {first} "):
        run_sweep(one, tmp_path, workers=1)
    assert path.read_bytes() == before  # left untouched


def test_a_live_lock_refuses_a_second_run(case, tmp_path):
    lock = tmp_path / LOCK_NAME
    with RunLock(tmp_path):  # held by "another run" in this very process
        with pytest.raises(LockError, match=f"in use by process {os.getpid()}"):
            run_sweep(case, tmp_path, workers=1)
        assert lock.read_text() == f"{os.getpid()}\n"  # the owner's lock is left alone
    assert not (tmp_path / JOURNAL_NAME).exists()


def test_a_lock_file_naming_a_live_but_unrelated_process_is_taken_over(case, tmp_path):
    # A run killed with kill -9 leaves its pid in .lock, and pids are reused (within
    # minutes on a busy machine): nobody holds the flock, so the folder is free.
    (tmp_path / LOCK_NAME).write_text("1\n")  # init: alive, and no sweep
    result = run_sweep(case, tmp_path, workers=1)
    assert result.counts["failed"] == 0 and len(list(result.points)) == 40


def test_a_stale_lock_is_taken_over(case, tmp_path):
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        capture_output=True,
        text=True,
        check=True,
    )
    pid = int(dead.stdout)
    (tmp_path / LOCK_NAME).write_text(f"{pid}\n")
    one = parse_case(CASE.replace("[0.0, 0.3]", "0.0").replace("num: 5", "num: 2"))
    result = run_sweep(one, tmp_path, workers=1)
    assert len(result.points) == 8 and not (tmp_path / LOCK_NAME).exists()


def test_bad_worker_count_is_refused(case, tmp_path):
    from rotorstab.errors import ConfigError

    with pytest.raises(ConfigError, match="workers"):
        run_sweep(case, tmp_path, workers=0)


def _pid(item: int) -> tuple[int, int]:
    return item, os.getpid()


def _start_method(monkeypatch: pytest.MonkeyPatch, start: str) -> None:
    """Local pools forked from this process, or loky's (``ROTORSTAB_FORK=0``)."""
    if start == "fork" and not forkpool.FORK_AVAILABLE:
        pytest.skip("no fork start on this platform")
    monkeypatch.setenv(forkpool.FORK_VARIABLE, "1" if start == "fork" else "0")


@pytest.mark.parametrize("start", ["fork", "loky"])
def test_a_small_stage_never_starts_a_pool(monkeypatch, start):
    _start_method(monkeypatch, start)
    monkeypatch.setattr(workers_module, "_warming", {})
    forkpool.discard_pool()
    out = [r for batch in workers_module.stream(_pid, list(range(50)), workers=2) for r in batch]
    assert sorted(i for i, _ in out) == list(range(50))
    assert {pid for _, pid in out} == {os.getpid()}
    assert workers_module._warming == {} and forkpool._pool is None  # no pool was started


@pytest.mark.parametrize("start", ["fork", "loky"])
def test_this_process_computes_while_the_pool_starts_and_hands_it_the_rest(monkeypatch, start):
    # Work that outweighs the pool's start-up at once: the pool starts, this process
    # computes the first chunks meanwhile, the workers take the rest once they are up.
    _start_method(monkeypatch, start)
    monkeypatch.setattr(workers_module, "_warming", {})
    monkeypatch.setattr(workers_module, "POOL_START_S", 0.0)
    monkeypatch.setattr(workers_module, "FORK_START_S", 0.0)
    monkeypatch.setattr(workers_module, "POOL_DISPATCH_S", 0.0)
    monkeypatch.setenv("ROTORSTAB_TEST_MAIN_PID", str(os.getpid()))
    items = list(range(400))
    pids = {}
    for batch in workers_module.stream(_slow_here, items, workers=2, size=10):
        pids.update(batch)
    assert sorted(pids) == items
    assert pids[0] == os.getpid()  # the first chunk is always computed here
    assert {pid for pid in pids.values() if pid != os.getpid()}  # and workers took some


def _slow_here(item: int) -> tuple[int, int]:
    """Slow in the test's process only (0.5 s a chunk), so the workers get work."""
    if str(os.getpid()) == os.environ.get("ROTORSTAB_TEST_MAIN_PID"):
        time.sleep(0.05)
    return item, os.getpid()
