"""Sweeps of more than 10⁶ points: the count and a time estimate first, then --yes.

Nothing here builds a large grid: the CLI decides from ``Case.num_points()`` and the
estimate computes single points by index (``grid_point``); the sweep itself is a stub.
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rotorstab.cli import app, sweep_command
from rotorstab.sweep import estimate as sweep_estimate
from rotorstab.sweep import grid as sweep_grid
from rotorstab.sweep import runner as sweep_runner
from rotorstab.sweep.case import parse_case
from rotorstab.sweep.grid import grid_point, grid_points, iter_grid_points

runner = CliRunner()


def _case_text(n_p: int, n_w: int) -> str:
    return (
        "name: big\nparameters:\n"
        f"  p: {{start: 1.0, stop: 1.5, num: {n_p}}}\n"
        f"  omega_zeta: {{start: 0.5, stop: 1.5, num: {n_w}}}\n"
    )


@pytest.fixture
def big(tmp_path: Path) -> Path:
    path = tmp_path / "big.yaml"
    path.write_text(_case_text(1001, 1001))
    return path


class _StopError(Exception):
    """Raised by the stub sweep: the CLI got past its checks."""


@pytest.fixture
def calls(monkeypatch):
    seen = []

    def fake_run_sweep(case, out_dir, *, workers, progress, **_):
        seen.append(case.num_points())
        raise _StopError

    monkeypatch.setattr(sweep_runner, "run_sweep", fake_run_sweep)

    def no_full_grid(case):
        raise AssertionError("the full grid must not be built before the check")

    monkeypatch.setattr(sweep_grid, "grid_points", no_full_grid)
    return seen


def _error_line(result) -> str:
    assert "Traceback" not in result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    return lines[0]


def test_without_yes_a_large_sweep_is_refused_with_count_and_estimate(big, tmp_path, calls):
    out = tmp_path / "out"
    result = runner.invoke(app, ["sweep", str(big), "-o", str(out), "-j", "2"])
    assert result.exit_code == 2
    line = _error_line(result)
    assert line.startswith("rotorstab: error: the sweep has 1,002,001 points")
    assert "estimated " in line and "with 2 workers" in line and "--yes" in line
    assert calls == [] and not out.exists()  # nothing started, no folder made


@pytest.mark.parametrize("flag", ["--yes", "-y"])
def test_with_yes_it_proceeds_and_notes_the_size(big, tmp_path, calls, flag):
    result = runner.invoke(app, ["sweep", str(big), "-o", str(tmp_path / "o"), flag])
    assert isinstance(result.exception, _StopError)  # reached run_sweep
    assert calls == [1001 * 1001]
    assert "rotorstab: note: the sweep has 1,002,001 points" in result.stderr


def test_yes_and_quiet_skip_the_estimate(big, tmp_path, calls, monkeypatch):
    def no_estimate(case, workers):
        raise AssertionError("not needed")

    monkeypatch.setattr(sweep_estimate, "estimate_seconds", no_estimate)
    result = runner.invoke(app, ["sweep", str(big), "-o", str(tmp_path / "o"), "-y", "-q"])
    assert isinstance(result.exception, _StopError) and calls == [1002001]
    assert result.stderr == ""


def test_a_million_points_exactly_needs_no_confirmation(tmp_path, calls):
    path = tmp_path / "m.yaml"
    path.write_text(_case_text(1000, 1000))
    result = runner.invoke(app, ["sweep", str(path), "-o", str(tmp_path / "o"), "-q"])
    assert isinstance(result.exception, _StopError) and calls == [10**6]


@pytest.mark.parametrize(("answer", "starts"), [("y\n", True), ("n\n", False), ("", False)])
def test_on_a_terminal_it_asks(big, tmp_path, calls, monkeypatch, answer, starts):
    monkeypatch.setattr(sweep_command, "_interactive", lambda: True)
    monkeypatch.setattr(sweep_estimate, "estimate_seconds", lambda case, workers: 7200.0)
    result = runner.invoke(app, ["sweep", str(big), "-o", str(tmp_path / "o")], input=answer)
    assert "the sweep has 1,002,001 points" in result.stderr
    assert "estimated 2.0 hours with 2 workers. Start it?" in result.stderr
    if starts:
        assert isinstance(result.exception, _StopError) and calls == [1002001]
    else:
        assert result.exit_code == 2 and calls == []
        # (A terminal echoes the answer and its newline; the test runner does not.)
        assert result.stderr.strip().endswith(
            "rotorstab: error: not started (not confirmed); --yes starts it without asking"
        )


# ----------------------------------------------------------------------------- grid by index
def test_grid_point_and_iterator_match_the_grid():
    case = parse_case(
        "parameters: {blades: [1, 3], p: [1.0, 1.1, 1.2], mu: [0.0, 0.3], hinge: [flap-lag,"
        " lag-flap]}\n"
    )
    full = grid_points(case)
    assert len(full) == case.num_points() == 24
    assert [grid_point(case, i) for i in range(len(full))] == full
    assert list(iter_grid_points(case)) == full
    for bad in (-1, 24):
        with pytest.raises(IndexError):
            grid_point(case, bad)


def test_grid_point_of_a_huge_grid_is_immediate():
    case = parse_case(_case_text(1001, 1001))
    started = time.perf_counter()
    last = grid_point(case, case.num_points() - 1)
    assert time.perf_counter() - started < 0.01
    assert (last["p"], last["omega_zeta"]) == (1.5, 1.5)
    assert grid_point(case, 1001)["p"] == case.parameters["p"][1]  # p varies slower


# ----------------------------------------------------------------------------- the estimate
def test_estimate_times_sample_points_and_scales(monkeypatch):
    case = parse_case(_case_text(101, 101))
    seen = []

    def slow_items(items, *args):
        # The workers' own batch path, timed on the batch after one warm-up point.
        seen.append([(point["p"], point["omega_zeta"]) for _, point in items])
        time.sleep(0.01 * len(items))

    monkeypatch.setattr(sweep_estimate, "evaluate_items", slow_items)
    seconds = sweep_estimate.estimate_seconds(case, workers=4, samples=3)
    warm_up, batch = seen
    assert warm_up == [(1.0, 0.5)]
    assert batch[0] == (1.0, 0.5) and batch[-1] == (1.5, 1.5) and len(batch) == 3
    expected = 0.01 * 101 * 101 / 4
    assert expected <= seconds < 3 * expected


@pytest.mark.parametrize(
    ("seconds", "text"),
    [(5, "5 s"), (600, "10 min"), (7200, "2.0 hours"), (3 * 86400, "3.0 days"),
     (2 * 365.25 * 86400, "2.0 years")],
)  # fmt: skip
def test_format_duration(seconds, text):
    assert sweep_estimate.format_duration(seconds) == text


def test_yes_is_recorded_in_the_reproducing_command(tmp_path):
    argv = sweep_command._command_line(
        tmp_path / "big.yaml", out=None, workers=2, method=None, tol=None, full_mbc=None,
        quiet=False, yes=True,
    )  # fmt: skip
    assert argv[-1] == "--yes"
    argv = sweep_command._command_line(
        tmp_path / "big.yaml", out=None, workers=2, method=None, tol=None, full_mbc=None,
        quiet=False,
    )  # fmt: skip
    assert "--yes" not in argv
