"""``rotorstab sweep`` end to end: real sweeps, progress, interruption, resumption.

A tiny 2 x 3 x 1 sweep runs in-process (``--workers 1``) in about a second; the
configs/smoke.yaml sweep with worker processes and a resume, and a real Ctrl-C, are
marked slow.
"""

from __future__ import annotations

import csv
import json
import os
import re
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from processes import LONG_CASE, alive, descendants, is_worker
from typer.testing import CliRunner

from rotorstab.cli import app
from rotorstab.sweep import runner as sweep_runner
from rotorstab.sweep.folder import LockError
from rotorstab.sweep.journal import JOURNAL_NAME
from rotorstab.sweep.records import record_spans

runner = CliRunner()
REPO = Path(__file__).resolve().parents[1]

TINY_CASE = """\
name: tiny
parameters:
  p: [1.0, 1.2]
  omega_zeta: [0.9, 1.2, 1.5]
  mu: 0.0
solver:
  tol: 1.0e-8
"""


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


@pytest.fixture
def tiny(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.yaml"
    path.write_text(TINY_CASE)
    return path


def test_tiny_sweep_writes_results_and_a_summary(tiny, tmp_path):
    out = tmp_path / "out"
    result = runner.invoke(app, ["sweep", str(tiny), "--out", str(out), "--workers", "1"])
    assert result.exit_code == 0, result.output
    summary = result.stdout.strip().splitlines()
    assert len(summary) == 1
    assert "6 points" in summary[0] and str(out) in summary[0] and "run.json" in summary[0]
    for name in ("points.csv", "exponents.csv", "boundary.csv", "boundary.png", "run.json"):
        assert (out / name).is_file(), name
    rows = _rows(out / "points.csv")
    assert len(rows) == 6
    assert all(r["status"] in ("ok", "unstable", "suspect") for r in rows)
    # Hover, flap-lag, zero damping: every point has a finite largest real exponent.
    assert all(r["max_real_exponent"] not in ("", "nan") for r in rows)
    record = json.loads((out / "run.json").read_text())
    assert record["command"][:3] == ["rotorstab", "sweep", str(tiny)]
    assert record["workers"] == 1 and record["n_points"] == 6
    # stderr is not a terminal here: plain progress lines, not a live bar.
    assert "points (" in result.stderr


def test_quiet_prints_no_progress(tiny, tmp_path):
    out = tmp_path / "out"
    result = runner.invoke(app, ["sweep", str(tiny), "-o", str(out), "-j", "1", "--quiet"])
    assert result.exit_code == 0, result.output
    assert result.stderr == ""


def test_overrides_reach_the_case(tiny, tmp_path):
    out = tmp_path / "out"
    args = ["sweep", str(tiny), "-o", str(out), "-j", "1", "-q"]
    result = runner.invoke(app, [*args, "--method", "rk45", "--tol", "1e-7", "--full-mbc"])
    assert result.exit_code == 0, result.output
    record = json.loads((out / "run.json").read_text())
    assert record["method"] == "rk45" and record["tol"] == 1e-7 and record["full_mbc"] is True
    assert record["command"] == [
        "rotorstab", "sweep", str(tiny), "--workers", "1", "--out", str(out),
        "--method", "rk45", "--tol", "1e-07", "--full-mbc", "--quiet",
    ]  # fmt: skip
    assert {r["method"] for r in _rows(out / "points.csv")} == {"rk45"}


def test_single_blade_overrides_the_file(tmp_path):
    path = tmp_path / "mbc.yaml"
    path.write_text(TINY_CASE + "  full_mbc: true\n")
    out = tmp_path / "out"
    result = runner.invoke(app, ["sweep", str(path), "-o", str(out), "-j", "1", "-q",
                                 "--single-blade"])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert json.loads((out / "run.json").read_text())["full_mbc"] is False


def test_an_interrupt_past_the_grid_does_not_undercount_the_saved_points(
    tiny, tmp_path, monkeypatch
):
    # During the refinement the journal holds the grid and the refined points done:
    # "6 points saved" said less than a rerun resumes.
    def interrupted(case, out_dir, *, workers, progress, **_):
        (out_dir / JOURNAL_NAME).write_text("")
        progress(6, 6)
        raise KeyboardInterrupt  # as the refinement computes

    monkeypatch.setattr(sweep_runner, "run_sweep", interrupted)
    out = tmp_path / "out"
    result = runner.invoke(app, ["sweep", str(tiny), "-o", str(out), "-q"])
    assert result.exit_code == 130
    assert result.stderr.strip().splitlines()[-1] == (
        "rotorstab: interrupted; all 6 grid points and the refined points computed so far"
        f" saved in {out / JOURNAL_NAME}; rerun the same command to resume"
    )


def test_keyboard_interrupt_reports_the_journal_and_exits_130(tiny, tmp_path, monkeypatch):
    def interrupted(case, out_dir, *, workers, progress, **_):
        progress(0, 6)
        (out_dir / JOURNAL_NAME).write_text("")  # what a real run leaves
        progress(4, 6)
        raise KeyboardInterrupt

    monkeypatch.setattr(sweep_runner, "run_sweep", interrupted)
    out = tmp_path / "out"
    result = runner.invoke(app, ["sweep", str(tiny), "-o", str(out), "-q"])
    assert result.exit_code == 130
    assert "Traceback" not in result.output
    line = result.stderr.strip().splitlines()[-1]
    assert line == (
        f"rotorstab: interrupted; 4 points saved in {out / JOURNAL_NAME};"
        " rerun the same command to resume"
    )


def test_a_sweep_error_is_one_line_exit_2(tiny, tmp_path, monkeypatch):
    def locked(case, out_dir, *, workers, progress, **_):
        raise LockError(f"{out_dir} is in use by another run (pid 12345)")

    monkeypatch.setattr(sweep_runner, "run_sweep", locked)
    result = runner.invoke(app, ["sweep", str(tiny), "-o", str(tmp_path / "o"), "-q"])
    assert result.exit_code == 2
    assert "Traceback" not in result.output
    lines = result.stderr.strip().splitlines()
    assert lines == [f"rotorstab: error: {tmp_path / 'o'} is in use by another run (pid 12345)"]


@pytest.mark.slow
def test_smoke_config_runs_and_resumes(tmp_path):
    out = tmp_path / "smoke"
    args = ["sweep", str(REPO / "configs" / "smoke.yaml"), "--out", str(out), "-q"]
    first = runner.invoke(app, args)
    assert first.exit_code == 0, first.output
    points = _rows(out / "points.csv")
    grid = [r for r in points if r["refined"] == "false"]  # then the refined points follow
    assert len(grid) == 96 and [int(r["index"]) for r in grid] == list(range(96))
    assert {r["status"] for r in points} <= {"ok", "unstable", "suspect", "failed"}
    assert any(r["status"] == "unstable" for r in points)  # the band around omega_zeta ~ p
    assert (out / "boundary.png").stat().st_size > 20_000
    assert len(_rows(out / "boundary.csv")) > 0

    second = runner.invoke(app, args)  # same command again: everything from the journal
    assert second.exit_code == 0, second.output
    assert "(96 resumed)" in second.stdout
    assert _rows(out / "points.csv") == points
    assert json.loads((out / "run.json").read_text())["resumed"] == 96


def _start_long_sweep(tmp_path):
    """A sweep of LONG_CASE in a subprocess, once its first point is journaled.

    Returns (process, command, output folder, journal path).
    """
    case = tmp_path / "long.yaml"
    case.write_text(LONG_CASE)
    out = tmp_path / "out"
    journal = out / JOURNAL_NAME
    command = [sys.executable, "-m", "rotorstab", "sweep", str(case), "--out", str(out), "-q"]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if journal.exists() and _records(journal) >= 2:  # header + 1 entry
            break
        time.sleep(0.05)
    if proc.poll() is not None:
        pytest.fail("the sweep finished before it could be interrupted")
    return proc, command, out, journal


def _records(journal: Path) -> int:
    """Complete records in a journal (the header and the entries)."""
    return len(record_spans(journal.read_bytes()))


def _interrupt(proc, signum, *, repeat: bool = False) -> str:
    """Send ``signum`` to the sweep, wait for it; it must exit 130 without a traceback.

    ``repeat``: send it again every 10 ms until the process is gone.
    """
    try:
        proc.send_signal(signum)
        deadline = time.monotonic() + 60
        while repeat and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
            proc.send_signal(signum)
        _stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr
    return stderr


@pytest.mark.slow
def test_ctrl_c_keeps_the_journal_and_the_same_command_resumes(tmp_path):
    proc, command, out, journal = _start_long_sweep(tmp_path)
    stderr = _interrupt(proc, signal.SIGINT)
    match = re.fullmatch(
        r"rotorstab: interrupted; (\d+) points saved in (.+); rerun the same command to resume",
        stderr.strip().splitlines()[-1],
    )
    assert match, stderr
    saved = int(match.group(1))
    entries = _records(journal) - 1
    assert Path(match.group(2)) == journal
    assert 1 <= saved <= entries < 300
    assert not (out / "run.json").exists()

    again = subprocess.run(command, capture_output=True, text=True, timeout=300, check=False)
    assert again.returncode == 0, again.stderr
    assert f"({entries} resumed)" in again.stdout
    assert len(_rows(out / "points.csv")) == 300


@pytest.mark.slow
def test_sigkill_of_the_whole_run_resumes_to_the_uninterrupted_result(tmp_path):
    # A real kill -9 of the sweep and its worker processes (the whole process group),
    # mid-run; the next run must take over the stale lock, drop a torn last line and
    # give exactly the points of a run that was never interrupted.
    case = tmp_path / "long.yaml"
    case.write_text(LONG_CASE)
    killed, clean = tmp_path / "killed", tmp_path / "clean"
    journal = killed / JOURNAL_NAME

    def command(out: Path) -> list[str]:
        return [sys.executable, "-m", "rotorstab", "sweep", str(case), "--out", str(out), "-q"]

    proc = subprocess.Popen(
        command(killed), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if journal.exists() and _records(journal) >= 2:
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the sweep finished before it could be killed"
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert (killed / ".lock").exists()  # left behind by the killed run
    saved = _records(journal) - 1
    data = journal.read_bytes()
    offset, length = record_spans(data)[-1]
    with journal.open("ab") as handle:
        handle.write(data[offset : offset + length // 2])  # as if torn mid-write
    assert 1 <= saved < 300

    again = subprocess.run(command(killed), capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert f"({saved} resumed)" in again.stdout
    fresh = subprocess.run(command(clean), capture_output=True, text=True, timeout=300)
    assert fresh.returncode == 0, fresh.stderr
    assert _rows(killed / "points.csv") == _rows(clean / "points.csv")
    assert (killed / "exponents.csv").read_bytes() == (clean / "exponents.csv").read_bytes()


@pytest.mark.slow
def test_sigterm_takes_the_ctrl_c_path_and_leaves_no_workers(tmp_path):
    # Once, SIGTERM killed the main process alone and its two loky workers (and the
    # resource tracker) lived on for minutes.
    proc, _command, _out, _journal = _start_long_sweep(tmp_path)
    # The sweep computes in its own process while its pool starts: wait for the workers
    # (its first child is the figure easel).
    deadline = time.monotonic() + 60
    children = descendants(proc.pid)
    while not any(map(is_worker, children)) and time.monotonic() < deadline:
        if proc.poll() is not None:
            break
        time.sleep(0.05)
        children = descendants(proc.pid)
    if not any(map(is_worker, children)):
        proc.kill()
        pytest.fail("no worker processes were seen")
    stderr = _interrupt(proc, signal.SIGTERM)
    assert stderr.strip().splitlines()[-1].startswith("rotorstab: interrupted; ")
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and any(alive(pid) for pid in children):
        time.sleep(0.2)
    assert not [pid for pid in children if alive(pid)]


@pytest.mark.slow
def test_a_second_sigterm_during_the_shutdown_changes_nothing(tmp_path):
    # A supervisor that repeats its SIGTERM (here every 10 ms until the process is gone)
    # must not turn the clean exit 130 into 143 (SIGTERM's default) during the shutdown.
    proc, _command, _out, _journal = _start_long_sweep(tmp_path)
    assert "rotorstab: interrupted" in _interrupt(proc, signal.SIGTERM, repeat=True)


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_a_full_stderr_costs_the_messages_not_the_results(tiny, tmp_path):
    # Progress, notes and status lines go to stderr: on a full device the sweep stopped
    # at its first progress line (no tables, exit 1) and `frequencies` exited 1 after
    # writing every file. Both finish now, exit 0, the results complete.
    out = tmp_path / "out"
    blade = Path(__file__).resolve().parents[1] / "configs" / "hingeless-blade.yaml"
    commands = [
        ["sweep", str(tiny), "-o", str(out / "sweep")],
        ["frequencies", str(blade), "--rpm", "0,380,3", "-o", str(out / "fan")],
    ]
    for command in commands:
        with open("/dev/full", "w") as full:
            done = subprocess.run(
                [sys.executable, "-m", "rotorstab", *command],
                stdout=subprocess.PIPE, stderr=full, text=True, timeout=300,
            )  # fmt: skip
        assert done.returncode == 0, command
        assert "wrote" in done.stdout or command[0] == "frequencies"
    assert (out / "sweep" / "run.json").is_file() and (out / "sweep" / "points.csv").is_file()
    assert (out / "fan" / "frequencies.csv").is_file() and (out / "fan" / "path.png").is_file()


def test_a_closed_stderr_costs_the_messages_not_the_results(tiny, tmp_path):
    # `2>&-`: Python starts with sys.stderr None; the first progress line raised
    # AttributeError and the sweep exited 1 without its tables.
    out = tmp_path / "out"
    command = [sys.executable, "-m", "rotorstab", "sweep", str(tiny), "-o", str(out)]
    done = subprocess.run(
        " ".join(map(shlex.quote, command)) + " 2>&-", shell=True, stdout=subprocess.PIPE,
        text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0 and "wrote" in done.stdout
    assert (out / "run.json").is_file() and (out / "points.csv").is_file()


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_a_full_stdout_loses_a_table_not_the_files_nor_the_truth(tmp_path):
    # `frequencies` printed its table before writing its files (all lost) and blamed
    # the folder ("free disk space or choose another --out").
    blade = Path(__file__).resolve().parents[1] / "configs" / "hingeless-blade.yaml"
    out = tmp_path / "fan"
    with open("/dev/full", "w") as full:
        done = subprocess.run(
            [sys.executable, "-m", "rotorstab", "frequencies", str(blade), "--rpm", "0,380,3",
             "-o", str(out)],
            stdout=full, stderr=subprocess.PIPE, text=True, timeout=300,
        )  # fmt: skip
    assert done.returncode == 1
    assert done.stderr.strip().endswith(
        "rotorstab: error: cannot write to standard output (No space left on device)"
    )
    assert (out / "frequencies.csv").is_file() and (out / "path.png").is_file()


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_a_full_stdout_fails_saying_where_the_results_are(tiny, tmp_path):
    # It said "No space left on device ... choose another --out": the folder was fine.
    out = tmp_path / "out"
    with open("/dev/full", "w") as full:
        done = subprocess.run(
            [sys.executable, "-m", "rotorstab", "sweep", str(tiny), "-o", str(out), "-q"],
            stdout=full, stderr=subprocess.PIPE, text=True, timeout=300,
        )  # fmt: skip
    assert done.returncode == 1
    assert done.stderr.strip() == (
        "rotorstab: error: cannot write the summary to standard output (No space left on"
        f" device); the results are in {out}/"
    )
    assert (out / "run.json").is_file() and (out / "points.csv").is_file()
