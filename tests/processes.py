"""Helpers of the tests that start, signal and kill real sweeps (Linux /proc).

Not a test module: ``test_cli_sweep.py`` and ``test_sweep_interrupts.py`` import it.
"""

from __future__ import annotations

import contextlib
import time
from pathlib import Path

#: 300 rk45 points: two workers busy for seconds, long enough to be interrupted (the
#: default vectorized cheb path can finish before the signal lands on a loaded machine).
LONG_CASE = """\
name: long
parameters:
  p: {start: 1.0, stop: 1.5, num: 12}
  omega_zeta: {start: 0.6, stop: 2.0, num: 25}
  mu: 0.3
solver:
  method: rk45
  tol: 1.0e-7
output:
  refine: off   # the grid alone: these tests are about interrupting it (refinement: test_refine)
"""


def descendants(pid: int) -> list[int]:
    """Every descendant of a process."""
    found, frontier = [], [pid]
    while frontier:
        parent = frontier.pop()
        for task in Path(f"/proc/{parent}/task").glob("*"):
            with contextlib.suppress(OSError, ValueError):
                for child in (task / "children").read_text().split():
                    found.append(int(child))
                    frontier.append(int(child))
    return found


def alive(pid: int) -> bool:
    """Whether a process exists and is not a zombie."""
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def wait_gone(pids: list[int], seconds: float) -> list[int]:
    """Wait up to ``seconds`` for the processes to end; those still alive."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and any(alive(p) for p in pids):
        time.sleep(0.1)
    return [p for p in pids if alive(p)]


def is_worker(pid: int) -> bool:
    """A sweep's worker: forked (named by rotorstab.sweep.forkpool), or loky's."""
    from rotorstab.sweep.forkpool import WORKER_NAME

    try:
        if (Path("/proc") / str(pid) / "comm").read_text().strip() == WORKER_NAME:
            return True
        return b"popen_loky" in (Path("/proc") / str(pid) / "cmdline").read_bytes()
    except OSError:
        return False


def parent_of(pid: int) -> int | None:
    """The OS parent of a process (None once it is gone)."""
    try:
        return int((Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[1])
    except (OSError, ValueError, IndexError):
        return None
