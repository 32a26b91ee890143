"""Output folder problems: unusable before the start, disk full during the sweep.

The tests run as root in CI, where permission bits do not stop writes; the failures
are made real where possible (a path through a regular file) and otherwise simulated
at the journal's own system-call indirections (``journal._os_open/_os_write/_os_fsync``),
so that the code under test (partial writes, truncation, the CLI's message) is the real
one. The properties: a clear one-line error with exit 1 before any work when the folder
is unusable; a sweep stopped by a full disk keeps every complete journal line, leaves
no torn line and no lock, and the same command then resumes to the same results.
"""

from __future__ import annotations

import csv
import errno
import os
from pathlib import Path

import pytest
from typer.testing import CliRunner

import rotorstab.output
from rotorstab.cli import app
from rotorstab.sweep import folder as folder_module
from rotorstab.sweep import journal as journal_module
from rotorstab.sweep import runner as sweep_runner
from rotorstab.sweep.folder import LOCK_NAME, LockError, RunLock, prepare_output_dir
from rotorstab.sweep.journal import JOURNAL_NAME, Journal, JournalError
from rotorstab.sweep.records import read_journal, record_spans

runner = CliRunner()

TINY_CASE = """\
name: tiny
parameters:
  p: [1.0, 1.2]
  omega_zeta: [0.9, 1.2, 1.5]
  mu: 0.0
solver:
  tol: 1.0e-8
"""


@pytest.fixture
def tiny(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.yaml"
    path.write_text(TINY_CASE)
    return path


def _error_line(result) -> str:
    assert "Traceback" not in result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("rotorstab: error: ")
    return lines[0]


def _never_called(*args, **kwargs):
    raise AssertionError("the sweep must not start")


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def _enospc(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


# ----------------------------------------------------------------------------- before the start
def test_prepare_creates_the_folder_and_leaves_no_probe(tmp_path):
    out = tmp_path / "a" / "b"
    assert prepare_output_dir(out) == out
    assert out.is_dir() and list(out.iterdir()) == []


def test_a_parent_that_is_a_file_fails_before_work(tiny, tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    monkeypatch.setattr(sweep_runner, "run_sweep", _never_called)
    result = runner.invoke(app, ["sweep", str(tiny), "-o", str(blocker / "out"), "-q"])
    assert result.exit_code == 1
    line = _error_line(result)
    assert str(blocker / "out") in line and "--out" in line


def test_out_that_is_a_file_says_so(tiny, tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    monkeypatch.setattr(sweep_runner, "run_sweep", _never_called)
    result = runner.invoke(app, ["sweep", str(tiny), "-o", str(blocker), "-q"])
    assert result.exit_code == 1
    line = _error_line(result)
    assert f"output path is a file, not a folder: {blocker}" in line
    assert blocker.read_text() == "x"


@pytest.mark.parametrize(
    ("where", "code", "hint"),
    [
        ("_os_open", errno.EACCES, "choose a writable --out"),
        ("_os_open", errno.EROFS, "read-only"),
        ("_os_write", errno.ENOSPC, "free disk space"),
        ("_os_write", errno.EDQUOT, "quota"),
        ("_os_fsync", errno.EIO, "check the disk"),
    ],
)
def test_unwritable_or_full_folder_fails_before_work(tiny, tmp_path, monkeypatch, where, code,
                                                     hint):  # fmt: skip
    def refuse(*args, **kwargs):
        raise OSError(code, os.strerror(code))

    monkeypatch.setattr(folder_module, where, refuse)  # the probe's own os calls
    monkeypatch.setattr(sweep_runner, "run_sweep", _never_called)
    out = tmp_path / "out"
    result = runner.invoke(app, ["sweep", str(tiny), "-o", str(out), "-q"])
    assert result.exit_code == 1
    line = _error_line(result)
    assert line == f"rotorstab: error: {os.strerror(code)}: {out}; " + line.split("; ", 1)[1]
    assert hint in line
    assert not any(out.iterdir())  # the probe file was removed


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes through permission bits")
def test_read_only_folder_for_a_normal_user(tiny, tmp_path, monkeypatch):
    locked = tmp_path / "ro"
    locked.mkdir(mode=0o500)
    monkeypatch.setattr(sweep_runner, "run_sweep", _never_called)
    result = runner.invoke(app, ["sweep", str(tiny), "-o", str(locked), "-q"])
    assert result.exit_code == 1
    assert "choose a writable --out" in _error_line(result)


# ----------------------------------------------------------------------------- the journal
def _journal(tmp_path: Path) -> Journal:
    journal, previous = Journal.open(tmp_path, "d" * 64, {"points": 4})
    assert previous == []
    journal.append([{"index": 0, "row": {}, "exponents": []}])
    return journal


def test_a_failed_append_is_cut_back_and_later_appends_refused(tmp_path, monkeypatch):
    journal = _journal(tmp_path)
    path = tmp_path / JOURNAL_NAME
    before = path.read_bytes()
    real_write = os.write
    calls = []

    def half_then_full(fd, data):
        calls.append(len(data))
        if len(calls) == 1:  # the kernel takes half of the batch, then the disk is full
            return real_write(fd, bytes(data[: len(data) // 2]))
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(journal_module, "_os_write", half_then_full)
    batch = [{"index": i, "row": {"x": "y" * 50}, "exponents": []} for i in (1, 2)]
    with pytest.raises(OSError) as info:
        journal.append(batch)
    assert info.value.errno == errno.ENOSPC and info.value.filename == str(path)
    assert len(calls) == 2  # the partial write was continued, then failed
    assert path.read_bytes() == before  # the half batch is gone, the last record whole
    with pytest.raises(JournalError, match="earlier write failed"):
        journal.append(batch)
    journal.close()  # does not raise again
    monkeypatch.undo()
    reopened, entries = Journal.open(tmp_path, "d" * 64, {"points": 4})
    assert [e["index"] for e in entries] == [0] and not reopened.dropped_torn_line
    reopened.close()


def test_a_failed_fsync_names_the_journal_and_close_does_not_raise(tmp_path, monkeypatch):
    journal = _journal(tmp_path)

    def eio(fd):
        raise OSError(errno.EIO, os.strerror(errno.EIO))

    monkeypatch.setattr(journal_module, "_os_fsync", eio)
    with pytest.raises(OSError) as info:
        journal.sync()
    assert info.value.filename == str(tmp_path / JOURNAL_NAME)
    journal.close()


def test_a_failed_fsync_at_close_is_reported(tmp_path, monkeypatch):
    journal = _journal(tmp_path)

    def eio(fd):
        raise OSError(errno.EIO, os.strerror(errno.EIO))

    monkeypatch.setattr(journal_module, "_os_fsync", eio)
    with pytest.raises(OSError):
        journal.close()


def test_a_full_disk_while_writing_the_header(tmp_path, monkeypatch):
    monkeypatch.setattr(journal_module, "_os_write", _enospc)
    with pytest.raises(OSError):
        Journal.open(tmp_path, "d" * 64, {})
    monkeypatch.undo()
    assert (tmp_path / JOURNAL_NAME).read_bytes() == b""
    journal, entries = Journal.open(tmp_path, "d" * 64, {})  # starts afresh
    assert entries == []
    journal.close()
    assert read_journal(tmp_path / JOURNAL_NAME)[0]["digest"] == "d" * 64


# ----------------------------------------------------------------------------- end to end
def test_disk_full_mid_sweep_stops_cleanly_and_resumes(tmp_path, monkeypatch):
    # 40 points: several journal batches however the runner batches (16 to 64 a batch).
    case = tmp_path / "forty.yaml"
    case.write_text(
        TINY_CASE.replace("[1.0, 1.2]", "[1.0, 1.1, 1.2, 1.3, 1.4]").replace(
            "[0.9, 1.2, 1.5]", "{start: 0.8, stop: 1.5, num: 8}"
        )
    )
    out = tmp_path / "out"
    real_write = os.write
    entry_writes = []

    def fill_up(fd, data):
        if len(entry_writes) >= 2:  # the disk is full now
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        if bytes(data[:3]) == b"RJ\x02":  # a batch of results, not the header/probe
            entry_writes.append(len(data))
            if len(entry_writes) == 2:  # half of the second batch gets out
                return real_write(fd, bytes(data[: len(data) // 2]))
        return real_write(fd, data)

    monkeypatch.setattr(journal_module, "_os_write", fill_up)
    args = ["sweep", str(case), "-o", str(out), "-j", "1", "-q"]
    first = runner.invoke(app, args)
    assert first.exit_code == 1, first.output
    line = _error_line(first)
    journal = out / JOURNAL_NAME
    assert line.startswith(f"rotorstab: error: No space left on device: {journal}; ")
    assert "rerun the same command to resume" in line
    data = journal.read_bytes()
    spans = record_spans(data)  # every record complete and intact, to the last byte
    assert sum(length for _, length in spans) == len(data)
    saved = len(spans) - 1
    assert saved >= 1 and f"{saved} points are saved in {journal}" in line
    assert not (out / LOCK_NAME).exists() and not (out / "points.csv").exists()

    monkeypatch.undo()  # space freed
    second = runner.invoke(app, args)
    assert second.exit_code == 0, second.output
    assert f"({saved} resumed)" in second.stdout
    resumed_rows = _rows(out / "points.csv")

    fresh = tmp_path / "fresh"
    third = runner.invoke(app, ["sweep", str(case), "-o", str(fresh), "-j", "1", "-q"])
    assert third.exit_code == 0, third.output
    assert resumed_rows == _rows(fresh / "points.csv")  # resuming changes no number


def test_an_os_error_while_writing_results_says_how_to_resume(tiny, tmp_path, monkeypatch):
    def fake_run(case, out_dir, *, workers, progress, **_):
        progress(6, 6)
        (out_dir / JOURNAL_NAME).write_text("")  # what a real run leaves
        return object()

    def full(result, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(tmp_path / "o" / "points.csv"))

    monkeypatch.setattr(sweep_runner, "run_sweep", fake_run)
    monkeypatch.setattr(rotorstab.output, "write_outputs", full)
    result = runner.invoke(app, ["sweep", str(tiny), "-o", str(tmp_path / "o"), "-q"])
    assert result.exit_code == 1
    line = _error_line(result)
    assert "points.csv; free disk space or choose another --out; 6 points are saved" in line
    assert line.endswith("rerun the same command to resume")


def test_the_folder_stays_locked_until_the_output_files_are_written(tiny, tmp_path, monkeypatch):
    out = tmp_path / "o"
    seen = {}

    def write(result, **kwargs):
        # A second run starting now would be refused: the first still holds the folder.
        with pytest.raises(LockError):
            RunLock(out).acquire()
        seen["checked"] = True
        return []

    monkeypatch.setattr(rotorstab.output, "write_outputs", write)
    result = runner.invoke(app, ["sweep", str(tiny), "-o", str(out), "-q"])
    assert result.exit_code == 0, result.output
    assert seen == {"checked": True}
    again = RunLock(out)
    again.acquire()  # and released after them
    again.release()


def test_a_folder_removed_during_the_run_is_not_said_to_hold_the_points(
    tiny, tmp_path, monkeypatch
):
    out = tmp_path / "o"

    def removed(case, out_dir, *, workers, progress, **_):
        progress(6, 6)
        for path in sorted(out_dir.iterdir()):
            path.unlink()
        raise FileNotFoundError(errno.ENOENT, os.strerror(errno.ENOENT), str(out / JOURNAL_NAME))

    monkeypatch.setattr(sweep_runner, "run_sweep", removed)
    result = runner.invoke(app, ["sweep", str(tiny), "-o", str(out), "-q"])
    assert result.exit_code == 1
    line = _error_line(result)
    assert "no point is saved" in line
    assert "rerun the same command to resume" not in line


def test_ctrl_c_after_the_folder_was_removed_does_not_claim_saved_points(
    tiny, tmp_path, monkeypatch
):
    def removed(case, out_dir, *, workers, progress, **_):
        progress(6, 6)
        for path in sorted(out_dir.iterdir()):
            path.unlink()
        raise KeyboardInterrupt

    monkeypatch.setattr(sweep_runner, "run_sweep", removed)
    out = tmp_path / "o"
    result = runner.invoke(app, ["sweep", str(tiny), "-o", str(out), "-q"])
    assert result.exit_code == 130
    assert result.stderr.strip().splitlines()[-1] == (
        f"rotorstab: interrupted; no point is saved ({out / JOURNAL_NAME} does not exist)"
    )


@pytest.mark.parametrize("how", ["deleted", "replaced"])
def test_a_journal_removed_under_the_run_stops_it_at_the_next_batch(tmp_path, how):
    journal, _ = Journal.open(tmp_path, "d" * 64, {"points": 4})
    journal.append([{"index": 0, "row": {}, "exponents": []}])
    journal.sync()
    (tmp_path / JOURNAL_NAME).unlink()
    if how == "replaced":  # the folder removed and a new run started in it
        (tmp_path / JOURNAL_NAME).write_text("{}\n")
    journal.append([{"index": 1, "row": {}, "exponents": []}])
    with pytest.raises(FileNotFoundError, match="deleted or replaced"):
        journal.sync()
    journal.close()


def test_points_are_never_read_back_from_another_runs_journal(tiny, tmp_path):
    # The folder removed mid-run and the same command started again there: the first
    # run's byte offsets must not be used on the second run's journal.
    from rotorstab.sweep.case import load_case
    from rotorstab.sweep.runner import run_sweep

    result = run_sweep(load_case(tiny), tmp_path / "o", workers=1)
    path = tmp_path / "o" / JOURNAL_NAME
    text = path.read_bytes()
    path.unlink()
    path.write_bytes(text)  # the same bytes, but another file
    with pytest.raises(FileNotFoundError, match="deleted or replaced"):
        list(result.points)
