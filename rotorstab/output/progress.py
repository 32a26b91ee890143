"""Progress of a running sweep on stderr: a live bar on a terminal, sparse lines elsewhere.

:func:`progress_reporter` returns a context manager whose value is the
``progress(done, total)`` callback that :func:`rotorstab.sweep.runner.run_sweep` calls
as results stream back. On a terminal it is a rich progress bar (points done/total,
rate, elapsed, ETA); when stderr is a pipe or a file (CI logs, ``2> log``) it prints a
plain line about every 10 % instead, so that a log shows the run is alive without being
flooded; ``quiet`` turns both off.
"""

from __future__ import annotations

import contextlib
import sys
import time
from collections.abc import Callable, Iterator
from typing import Any, TextIO

__all__ = ["ProgressCallback", "progress_reporter"]

ProgressCallback = Callable[[int, int], None]


def _format_seconds(seconds: float) -> str:
    seconds = max(0, round(seconds))
    minutes, s = divmod(seconds, 60)
    hours, m = divmod(minutes, 60)
    return f"{hours}:{m:02d}:{s:02d}" if hours else f"{m}:{s:02d}"


class _Tracker:
    """Last (done, total) seen and the throughput since the first report."""

    def __init__(self) -> None:
        self.done = 0
        self.total = 0
        self.first: tuple[float, int] | None = None  # (time, done) at the first report
        self.last = 0.0  # time of the latest report

    def update(self, done: int, total: int) -> None:
        now = time.perf_counter()
        if self.first is None:
            # Points resumed from the journal arrive at once; the rate counts new work.
            self.first = (now, done)
        self.done, self.total, self.last = done, total, now

    def rate(self) -> float | None:
        # Up to the latest report, not to now: the bar keeps redrawing after the last
        # point (while boundaries are refined) and the rate must not decay meanwhile.
        if self.first is None:
            return None
        elapsed = self.last - self.first[0]
        if elapsed <= 0 or self.done <= self.first[1]:
            return None
        return (self.done - self.first[1]) / elapsed


class _LineReporter:
    """Plain lines every ~10 % (and at the end) for non-terminal stderr."""

    def __init__(
        self, stream: TextIO, when_done: str | None = None, steps: int = 10, unit: str = "points"
    ) -> None:
        self.stream: TextIO | None = stream
        self.when_done = when_done
        self.unit = unit
        self.steps = steps
        self.tracker = _Tracker()
        self.last_step = -1

    def __call__(self, done: int, total: int) -> None:
        self.tracker.update(done, total)
        step = self.steps if total <= 0 else (done * self.steps) // total
        if step == self.last_step or self.stream is None:
            return
        self.last_step = step
        rate = self.tracker.rate()
        text = f"rotorstab: {done}/{total} {self.unit} ({100 * done / max(total, 1):.0f}%)"
        if rate:
            text += f", {rate:.1f} pts/s" if self.unit == "points" else f", {rate:.2f}/s"
            if done < total:
                text += f", ETA {_format_seconds((total - done) / rate)}"
        self._emit(text)
        if self.when_done and total > 0 and done >= total:
            self._emit(f"rotorstab: {self.when_done} ...")

    def _emit(self, text: str) -> None:
        if self.stream is None:
            return
        try:
            print(text, file=self.stream, flush=True)
        except (OSError, ValueError):
            # The reader went away (`2>&1 | head`), the stream was closed or its device
            # is full (`2>/dev/full`): the sweep goes on, silently, rather than dying
            # for a progress line (it used to stop before its tables, exit 1).
            self.stream = None


@contextlib.contextmanager
def progress_reporter(
    *,
    quiet: bool = False,
    stream: TextIO | None = None,
    description: str = "sweep",
    when_done: str | None = None,
    unit: str = "points",
    lines: bool = True,
) -> Iterator[ProgressCallback]:
    """Context manager yielding a ``progress(done, total)`` callback.

    Parameters
    ----------
    quiet : bool
        Report nothing.
    stream : text stream, optional
        Where to report (default ``sys.stderr``).
    description : str
        Text in front of the bar.
    when_done : str, optional
        What happens after the last point (e.g. "refining boundaries"), shown once all
        points are done so that a full bar that waits does not look like a hang.
    unit : str
        What is counted (``"points"``; ``"speeds"`` for a fan plot).
    lines : bool
        Where ``stream`` is not a terminal, print the plain ~10 % lines (else nothing).

    Yields
    ------
    callable
        ``progress(done, total)``.
    """
    stream = sys.stderr if stream is None else stream
    if quiet:
        yield lambda done, total: None
        return
    isatty = getattr(stream, "isatty", None)
    if not (callable(isatty) and isatty()):
        yield _LineReporter(stream, when_done, unit=unit) if lines else lambda done, total: None
        return

    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    class _RateColumn(TextColumn):
        """Points per second of new work (resumed points excluded)."""

        def __init__(self, tracker: _Tracker) -> None:
            super().__init__("")
            self.tracker = tracker

        def render(self, task: Any) -> Any:
            from rich.text import Text

            rate = self.tracker.rate()
            if unit != "points":
                return Text(f"{rate:6.2f}/s" if rate else "     -/s", style="cyan")
            return Text(f"{rate:6.1f} pts/s" if rate else "     - pts/s", style="cyan")

    tracker = _Tracker()
    columns = (
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn(unit),
        _RateColumn(tracker),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
    )
    with Progress(*columns, console=Console(file=stream), transient=False) as bar:
        task = bar.add_task(description, total=None)

        def update(done: int, total: int) -> None:
            tracker.update(done, total)
            text = description
            if when_done and total > 0 and done >= total:
                text = f"{description}: {when_done}"
            bar.update(task, completed=done, total=total, description=text)

        yield update
