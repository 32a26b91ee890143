"""Interruptions a sweep must survive: a kill -9 of the main process alone, runs that
start at the same time, points whose worker was killed, and temporary files of a
killed write.

* ``kill -9`` of the sweep's process (not its group): its loky workers end themselves
  (:func:`rotorstab.sweep.parentwatch.watch_parent`), so nothing keeps the terminal's
  pipes open.
* :class:`~rotorstab.sweep.folder.RunLock` holds an ``flock``: of many runs that start
  at once, on a fresh folder or one with a dead run's lock, exactly one wins; and two
  journals opened at once get one header.
* A point journaled as ``failed`` / ``worker died: ...`` is computed again on resume.
* Stale ``.<name>.<random>.tmp`` files are removed when a run takes the lock.

The process contests fork their contenders from one helper interpreter (one import of
rotorstab, then ``os.fork``), so that 20 contenders cost well under a second.
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from processes import LONG_CASE, alive, descendants, is_worker, parent_of, wait_gone

from rotorstab.sweep import parentwatch, records
from rotorstab.sweep import workers as workers_module
from rotorstab.sweep.case import parse_case
from rotorstab.sweep.folder import LOCK_NAME, LockError, RunLock, remove_stale_temp_files
from rotorstab.sweep.journal import JOURNAL_NAME, JournalError
from rotorstab.sweep.lazygrid import Grid
from rotorstab.sweep.records import read_journal, record_spans
from rotorstab.sweep.runner import _dead_entry, run_sweep
from rotorstab.sweep.store import ResultStore, worker_died

REPO = Path(__file__).resolve().parents[1]

# 3 x 4 = 12 points, no p-omega plane; in-process in a fraction of a second.
SMALL_CASE = """
name: small
parameters:
  p: {start: 1.0, stop: 1.3, num: 3}
  mu: [0.0, 0.1, 0.2, 0.4]
solver:
  method: cheb
  tol: 1.0e-8
"""


# ----------------------------------------------------------------------------- 1: orphans
@pytest.mark.slow
def test_kill_9_of_the_main_process_alone_ends_its_workers(tmp_path):
    # `rotorstab sweep big.yaml | cat` hung forever after a kill -9 of the sweep: its two
    # loky workers (and loky's resource trackers) lived on, holding the pipe open.
    case = tmp_path / "long.yaml"
    case.write_text(LONG_CASE)
    out = tmp_path / "out"
    journal = out / JOURNAL_NAME
    command = [sys.executable, "-m", "rotorstab", "sweep", str(case), "--out", str(out), "-q"]
    proc = subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True
    )
    children: list[int] = []
    try:
        deadline = time.monotonic() + 120
        workers: list[int] = []
        while time.monotonic() < deadline and proc.poll() is None:
            # A point is in, and the pool (started while the sweep computes) is up.
            if journal.exists() and len(record_spans(journal.read_bytes())) >= 2:
                children = descendants(proc.pid)  # the workers, and the figure easel
                workers = [p for p in children if is_worker(p)]
                if len(workers) == 2:
                    break
            time.sleep(0.05)
        assert proc.poll() is None, "the sweep finished before it could be killed"
        assert len(workers) == 2, children
        assert all(parent_of(p) == proc.pid for p in workers)  # forked by the sweep itself
        os.kill(proc.pid, signal.SIGKILL)  # the main process only, not its group
        proc.wait(timeout=30)
        assert wait_gone(children, 10) == []
        # Nothing holds the pipes any more: reading them ends (`| cat` returns).
        proc.communicate(timeout=10)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)  # whatever of the group is left
        if proc.poll() is None:
            proc.kill()
        proc.communicate(timeout=30)


WATCHED_CHILD = """
import os, sys, time
from rotorstab.sweep.parentwatch import watch_parent
watch_parent(int(sys.argv[1]))
print("watching", flush=True)
time.sleep(60)
"""

# The parent of WATCHED_CHILD: starts it, says its pid, and waits to be killed.
PARENT = """
import subprocess, sys, time
child = subprocess.Popen([sys.executable, "-c", sys.argv[1], str(__import__("os").getpid())],
                         stdout=subprocess.PIPE, text=True)
assert child.stdout.readline() == "watching\\n"
print(child.pid, flush=True)
time.sleep(60)
"""


def test_a_worker_ends_itself_when_its_parent_dies(tmp_path):
    parent = subprocess.Popen(
        [sys.executable, "-c", PARENT, WATCHED_CHILD],
        stdout=subprocess.PIPE, text=True, start_new_session=True,
    )  # fmt: skip
    try:
        child = int(parent.stdout.readline())
        assert alive(child)
        parent.kill()
        parent.wait(timeout=30)
        assert wait_gone([child], 5) == []
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(parent.pid, signal.SIGKILL)
        parent.wait(timeout=30)
        parent.stdout.close()


def _watchers() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name == "rotorstab-parent-watch"]


def test_no_watch_thread_in_the_main_process():
    assert _watchers() == []
    parentwatch.watch_parent(os.getpid())  # a task run in the sweep's own process
    parentwatch.watch_parent(None)  # a dask worker
    out = list(workers_module.stream(abs, [-1, -2, -3], workers=1))
    assert out == [[1], [2], [3]] and _watchers() == []


# ----------------------------------------------------------------------------- 2: the lock
# Forks N contenders that all wait on one pipe and then, at the same instant, take the
# lock (or open the journal); the winners hold it until every contender has answered.
CONTEST = r"""
import json, os, sys
from pathlib import Path
from rotorstab.sweep.folder import LockError, RunLock
from rotorstab.sweep.journal import Journal

what, folder, n = sys.argv[1], Path(sys.argv[2]), int(sys.argv[3])
go_r, go_w = os.pipe()
res_r, res_w = os.pipe()
stop_r, stop_w = os.pipe()
pids = []
for _ in range(n):
    pid = os.fork()
    if pid == 0:
        os.close(go_w)
        os.close(stop_w)
        os.read(go_r, 1)  # returns for all at once when the parent closes go_w
        try:
            if what == "lock":
                RunLock(folder).acquire()
            else:
                Journal.open(folder, "d" * 64, {"points": 1})[0].close()
            answer = {"pid": os.getpid(), "won": True}
        except LockError as exc:
            answer = {"pid": os.getpid(), "won": False, "message": str(exc)}
        except BaseException as exc:
            answer = {"pid": os.getpid(), "error": repr(exc)}
        os.write(res_w, (json.dumps(answer) + "\n").encode())
        os.read(stop_r, 1)  # hold the lock until the parent has every answer
        os._exit(0)
    pids.append(pid)
os.close(go_r)
os.close(go_w)  # go
data = b""
while data.count(b"\n") < n:
    data += os.read(res_r, 65536)
os.close(stop_w)
for pid in pids:
    os.waitpid(pid, 0)
print(json.dumps([json.loads(line) for line in data.splitlines()]))
"""


def _contest(what: str, folder: Path, n: int = 20) -> list[dict]:
    done = subprocess.run(
        [sys.executable, "-c", CONTEST, what, str(folder), str(n)],
        capture_output=True, text=True, timeout=120, check=True,
    )  # fmt: skip
    answers = json.loads(done.stdout)
    assert len(answers) == n and not [a for a in answers if "error" in a], answers
    return answers


def _dead_pid() -> int:
    done = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    return int(done.stdout)


@pytest.mark.parametrize("start", ["fresh", "stale"])
def test_of_many_simultaneous_runs_exactly_one_takes_the_lock(tmp_path, start):
    # Two runs that found the same stale lock once both took it (10 of 40 trials).
    dead = _dead_pid()
    for trial in range(3):
        folder = tmp_path / f"t{trial}"
        folder.mkdir()
        if start == "stale":
            (folder / LOCK_NAME).write_text(f"{dead}\n")
        answers = _contest("lock", folder)
        winners = [a["pid"] for a in answers if a["won"]]
        assert len(winners) == 1, answers
        for loser in (a for a in answers if not a["won"]):
            assert f"is in use by process {winners[0]} " in loser["message"], loser
        # The winner died with its lock held: the file is left, with its pid.
        assert (folder / LOCK_NAME).read_text() == f"{winners[0]}\n"


def test_simultaneous_journal_opens_write_one_header(tmp_path):
    # Two headers made every later run fail with "entry for point None does not match".
    for trial in range(3):
        folder = tmp_path / f"t{trial}"
        folder.mkdir()
        _contest("journal", folder)
        data = (folder / JOURNAL_NAME).read_bytes()
        assert record_spans(data) == [(0, len(data))]  # one record: the header
        assert read_journal(folder / JOURNAL_NAME)[0]["digest"] == "d" * 64


def _swept_twice(tmp_path):
    """SMALL_CASE swept into ``ref`` and into ``run``: (case, reference, out, journal, records).

    ``records``: the journal's records as bytes, the header first.
    """
    case = parse_case(SMALL_CASE, "small.yaml")
    reference = run_sweep(case, tmp_path / "ref", workers=1)
    out = tmp_path / "run"
    run_sweep(case, out, workers=1)
    path = out / JOURNAL_NAME
    data = path.read_bytes()
    return case, reference, out, path, [data[a : a + n] for a, n in record_spans(data)]


def test_a_journal_with_a_repeated_header_is_read(tmp_path):
    # A folder damaged by the race above resumes instead of being refused...
    case, reference, out, path, lines = _swept_twice(tmp_path)
    path.write_bytes(lines[0] + lines[0] + b"".join(lines[1:5]) + lines[0] + b"".join(lines[5:]))
    again = run_sweep(case, out, workers=1)
    assert again.resumed == 12 and again.points == reference.points
    # ... but not one that mixes in another case's header.
    other = read_journal(path)[0] | {"digest": "e" * 64}
    path.write_bytes(lines[0] + records.encode_header(other) + b"".join(lines[1:]))
    with pytest.raises(JournalError, match="different case"):
        run_sweep(case, out, workers=1)


HOLDER = """
import sys, time
from pathlib import Path
from rotorstab.sweep.folder import RunLock
lock = RunLock(Path(sys.argv[1]))
lock.acquire()
print("held", flush=True)
time.sleep(60)
"""


def _holder(folder: Path) -> subprocess.Popen:
    proc = subprocess.Popen(
        [sys.executable, "-c", HOLDER, str(folder)], stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout.readline() == "held\n"
    return proc


def test_a_live_holder_is_named_and_a_killed_ones_lock_is_taken_over(tmp_path):
    proc = _holder(tmp_path)
    try:
        with pytest.raises(LockError, match=f"in use by process {proc.pid} "):
            RunLock(tmp_path).acquire()
        assert (tmp_path / LOCK_NAME).read_text() == f"{proc.pid}\n"
    finally:
        proc.kill()  # kill -9: no chance to release
        proc.wait(timeout=30)
        proc.stdout.close()
    assert (tmp_path / LOCK_NAME).read_text() == f"{proc.pid}\n"  # left behind
    with RunLock(tmp_path) as lock:
        assert lock.held and (tmp_path / LOCK_NAME).read_text() == f"{os.getpid()}\n"
    assert not lock.held and not (tmp_path / LOCK_NAME).exists()


def test_a_second_lock_in_the_same_process_is_refused(tmp_path):
    with RunLock(tmp_path) as first:
        second = RunLock(tmp_path)
        with pytest.raises(LockError, match=f"in use by process {os.getpid()} "):
            second.acquire()
        assert not second.held
        second.release()  # not held: leaves the owner's lock alone
        assert first.held and (tmp_path / LOCK_NAME).read_text() == f"{os.getpid()}\n"
    with RunLock(tmp_path):  # free again
        pass


@pytest.mark.parametrize("kind", ["link", "dangling link", "fifo"])
def test_a_lock_that_is_not_a_regular_file_is_refused_and_nothing_it_names_is_touched(
    tmp_path, kind
):
    # A .lock planted as a link made the run truncate and write its pid into the file
    # the link named (any file, for a run as root); a FIFO gave a message naming none.
    folder, victim = tmp_path / "out", tmp_path / "victim.txt"
    folder.mkdir()
    lock = folder / LOCK_NAME
    if kind == "fifo":
        os.mkfifo(lock)
    else:
        if kind == "link":
            victim.write_text("precious\n")
        lock.symlink_to(victim)
    with pytest.raises(LockError, match=rf"^{lock} is (a symbolic link|a FIFO); allowed: "):
        RunLock(folder).acquire()
    if kind == "link":
        assert victim.read_text() == "precious\n"
    else:
        assert not victim.exists()  # a dangling link's target is not created


# ----------------------------------------------------------------------------- 3: dead workers
def _case_store(tmp_path: Path) -> ResultStore:
    case = parse_case(SMALL_CASE, "small.yaml")
    return ResultStore(tmp_path / JOURNAL_NAME, Grid(case), case.swept())


def _entry(store: ResultStore, index: int, status: str, reason: str = "") -> dict:
    row = {"status": status, "reason": reason, "max_real_exponent": -0.1}
    return {"index": index, "row": row, "exponents": [[-0.1, 0.0, 0.9]]}


def test_worker_died_rows_read_back_are_missing_and_replaced_by_later_ones(tmp_path):
    store = _case_store(tmp_path)
    died = _dead_entry((3, Grid(parse_case(SMALL_CASE))[3]), "worker died: SIGKILL", method="x")
    assert worker_died(died["row"])
    assert not worker_died(_entry(store, 0, "failed", "no trim")["row"])
    assert store.record(_entry(store, 0, "failed", "no trim"), 10)
    assert store.record(died, 20)
    assert store.record(_entry(store, 5, "ok"), 30)
    assert not store.record(_entry(store, 5, "unstable"), 35)  # the first entry wins...
    assert store.record(_entry(store, 3, "failed", "worker died: again"), 40)  # ...except
    assert store.done == 2 and store.offsets[3] == 40  # over a dead worker's row
    assert store.record(_entry(store, 3, "ok"), 50)
    assert store.done == 3 and store.offsets[3] == 50 and store.status[3] == 0
    assert not store.record(_entry(store, 3, "unstable"), 60)

    other = _case_store(tmp_path)
    other.record(died, 20)
    assert 3 in other.missing() and other.done == 0
    # Once the run computes, a point that kills its worker again is this run's result.
    assert other.record(_entry(other, 3, "failed", "worker died: again"), 70)
    assert other.done == 1 and other.offsets[3] == 70
    assert not other.record(_entry(other, 3, "ok"), 80)


def test_resume_recomputes_points_whose_worker_died(tmp_path):
    case, reference, out, path, lines = _swept_twice(tmp_path)
    killed = {}
    for n in (2, 7):  # as the out-of-memory killer would have left them
        entry = records.decode_entry(lines[n][records.FRAME.size :])
        point = {k: entry["row"][k] for k in Grid(case)[entry["index"]]}
        dead = _dead_entry((entry["index"], point), "worker died: terminated (SIGKILL)",
                           method=case.method)  # fmt: skip
        killed[entry["index"]] = dead
        lines[n] = records.encode_entry(dead)
    path.write_bytes(b"".join(lines))

    again = run_sweep(case, out, workers=1)
    assert again.resumed == 10 and again.counts["failed"] == reference.counts["failed"]
    assert again.points == reference.points and again.exponents == reference.exponents
    indices = [entry["index"] for entry in read_journal(path)[1:]]
    assert sorted(indices) == sorted([*range(12), *killed])  # the dead rows stay, unused
    third = run_sweep(case, out, workers=1)  # nothing left to do
    assert third.resumed == 12 and third.points == reference.points


def _csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


@pytest.mark.slow
def test_a_point_killed_by_the_oom_killer_is_computed_on_the_rerun(tmp_path):
    smoke = str(REPO / "configs" / "smoke.yaml")

    def sweep(out: Path, **env: str) -> subprocess.CompletedProcess:
        command = [sys.executable, "-m", "rotorstab", "sweep", smoke, "--out", str(out), "-q"]
        environment = {k: v for k, v in os.environ.items() if k != "ROTORSTAB_TEST_KILL_INDEX"}
        done = subprocess.run(
            command, capture_output=True, text=True, timeout=300, env={**environment, **env}
        )
        assert done.returncode == 0, done.stderr
        return done

    wd, clean = tmp_path / "wd", tmp_path / "clean"
    sweep(wd, ROTORSTAB_TEST_KILL_INDEX="50")
    rows = _csv(wd / "points.csv")
    assert [r["index"] for r in rows if r["status"] == "failed"] == ["50"]
    assert rows[50]["reason"].startswith("worker died: ")

    again = sweep(wd)
    assert "(95 resumed)" in again.stdout
    sweep(clean)
    rows = _csv(wd / "points.csv")
    grid = [r for r in rows if r["refined"] == "false"]  # the refined points follow
    assert len(grid) == 96 and not [r for r in rows if r["status"] == "failed"]
    assert rows == _csv(clean / "points.csv")
    for name in ("exponents.csv", "boundary.csv"):
        assert (wd / name).read_bytes() == (clean / name).read_bytes(), name


# ----------------------------------------------------------------------------- 4: temp files
OLD = time.time() - 3600

WRITER = """
import importlib.util, sys, time
spec = importlib.util.spec_from_file_location("atomic", sys.argv[1])
atomic = importlib.util.module_from_spec(spec)
spec.loader.exec_module(atomic)
with atomic.atomic_open(sys.argv[2]) as handle:
    handle.write("half of a table")
    handle.flush()
    print("writing", flush=True)
    time.sleep(60)
"""


def _old(path: Path) -> Path:
    """``path`` created (if needed) and last modified an hour ago."""
    if not path.exists():
        path.write_text("x")
    os.utime(path, (OLD, OLD), follow_symlinks=False)
    return path


def test_stale_temp_files_are_removed_when_the_lock_is_taken(tmp_path):
    names = (".points.csv.k2_9xqab.tmp", ".run.json.abcdefgh.tmp", ".boundary.png.0123456_.tmp")
    stale = [_old(tmp_path / name) for name in names]
    fresh = tmp_path / ".points.csv.fresh123.tmp"  # just written: may be being created
    fresh.write_text("x")
    others = (".points.csv.tmp", "points.csv.abcdefgh.tmp", ".points.csv.ABCDEFGH.tmp",
              ".points.csv.abcdefg.tmp", ".points.csv.abcdefgh.tmpx", "notes.tmp",
              "journal.jsonl", ".lock.tmp")  # fmt: skip
    kept = [fresh, *(_old(tmp_path / name) for name in others)]
    folder = tmp_path / ".sub.abcdefgh.tmp"  # a folder, not a file
    folder.mkdir()
    nested = _old(folder / ".points.csv.abcdefgh.tmp")  # not in the output folder itself
    link = tmp_path / ".exponents.csv.linkname.tmp"
    link.symlink_to(nested)
    _old(link)
    kept += [folder, nested, link]

    refused = RunLock(tmp_path)
    with RunLock(tmp_path):
        # Taking the lock cleaned up; a refused run touches nothing.
        assert [p for p in stale if p.exists()] == []
        assert [p for p in kept if not p.is_symlink() and not p.exists()] == []
        late = _old(tmp_path / ".points.csv.late1234.tmp")
        with pytest.raises(LockError):
            refused.acquire()
        assert late.exists()
    with RunLock(tmp_path):
        assert not late.exists()
    assert [p for p in kept if not p.is_symlink() and not p.exists()] == []
    assert link.is_symlink()


def test_a_killed_writers_temp_file_is_removed_a_live_writers_is_not(tmp_path):
    atomic = REPO / "rotorstab" / "output" / "atomic.py"
    (tmp_path / "points.csv").write_text("old")
    writer = subprocess.Popen(
        [sys.executable, "-c", WRITER, str(atomic), str(tmp_path / "points.csv")],
        stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert writer.stdout.readline() == "writing\n"
        (temp,) = tmp_path.glob(".points.csv.*.tmp")
        _old(temp)
        assert remove_stale_temp_files(tmp_path) == []  # its writer lives
    finally:
        writer.kill()  # kill -9 mid-write
        writer.wait(timeout=30)
        writer.stdout.close()
    assert temp.exists() and (tmp_path / "points.csv").read_text() == "old"
    run_sweep(parse_case(SMALL_CASE, "small.yaml"), tmp_path, workers=1)
    assert not temp.exists()
    assert list(tmp_path.glob(".*.tmp")) == []
