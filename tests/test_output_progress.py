"""Progress reporting: sparse plain lines off a terminal, nothing when quiet."""

from __future__ import annotations

import io

from rotorstab.output.progress import progress_reporter


def test_plain_lines_about_every_ten_percent():
    stream = io.StringIO()  # not a TTY
    with progress_reporter(stream=stream, when_done="refining boundaries") as report:
        report(0, 200)
        for done in range(1, 201):
            report(done, 200)
    lines = stream.getvalue().splitlines()
    assert 10 <= len(lines) <= 13
    assert lines[0] == "rotorstab: 0/200 points (0%)"
    assert lines[-2].startswith("rotorstab: 200/200 points (100%)")
    assert lines[-1] == "rotorstab: refining boundaries ..."


def test_quiet_reports_nothing():
    stream = io.StringIO()
    with progress_reporter(quiet=True, stream=stream) as report:
        report(5, 10)
    assert stream.getvalue() == ""


class _FakeTerminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_terminal_gets_a_bar():
    stream = _FakeTerminal()
    with progress_reporter(stream=stream, description="demo") as report:
        report(0, 4)
        report(4, 4)
    text = stream.getvalue()
    assert "demo" in text and "4/4" in text and "pts/s" in text


class _ClosedPipe(io.StringIO):
    def write(self, text):
        raise BrokenPipeError(32, "Broken pipe")


def test_a_reader_that_went_away_silences_the_progress_not_the_sweep():
    # `rotorstab sweep ... 2>&1 | head`: the pipe closes after a few lines; the sweep
    # must go on (it used to stop with exit 1 and no message).
    with progress_reporter(stream=_ClosedPipe()) as report:
        for done in range(0, 101, 10):
            report(done, 100)


def test_other_units_and_no_lines_off_a_terminal():
    stream = io.StringIO()
    with progress_reporter(stream=stream, unit="speeds") as report:
        report(0, 4)
        report(4, 4)
    assert stream.getvalue().splitlines()[0] == "rotorstab: 0/4 speeds (0%)"
    quiet = io.StringIO()
    with progress_reporter(stream=quiet, unit="speeds", lines=False) as report:
        report(4, 4)
    assert quiet.getvalue() == ""
    terminal = _FakeTerminal()
    with progress_reporter(stream=terminal, description="fan plot", unit="speeds") as report:
        report(3, 3)
    assert "fan plot" in terminal.getvalue() and "speeds" in terminal.getvalue()
