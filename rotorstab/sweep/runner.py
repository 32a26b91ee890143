"""Run a sweep: every grid point through the workers, journaled, then the boundaries.

:func:`run_sweep` is the one entry point. It locks the output folder, reads back
what an earlier run of the same case finished (the journal), computes the missing
points in batches on the worker pool, appends each result to the journal as it
arrives, and, when p and ω_ζ are both swept, refines the stability boundaries. The
numbers do not depend on the worker count or batching: each point is computed the
same way (single-threaded BLAS) and the rows are put back in grid order.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rotorstab.sweep.batch import evaluate_items
from rotorstab.sweep.boundary import BoundaryCurve, find_boundaries, plane_axes
from rotorstab.sweep.case import Case
from rotorstab.sweep.grid import grid_points
from rotorstab.sweep.journal import Journal, JournalError, RunLock
from rotorstab.sweep.point import (
    PARAMETER_COLUMNS,
    POINT_COLUMNS,
    evaluate_point,
)
from rotorstab.sweep.workers import check_workers, stream

__all__ = [
    "EXPONENT_COLUMNS",
    "PANEL_KEYS",
    "POINT_COLUMNS",
    "STATUSES",
    "BoundaryCurve",
    "SweepResult",
    "evaluate_point",
    "exponent_columns",
    "run_sweep",
]

#: Fixed columns of ``exponents``; the swept keys of the case go between ``index`` and
#: ``real`` (see :func:`exponent_columns`).
EXPONENT_COLUMNS: list[str] = ["index", "real", "imag", "modulus"]
#: Every status a point can have.
STATUSES = ("ok", "unstable", "failed", "suspect")
#: Swept parameters that split the plots into panels.
PANEL_KEYS = ("blades", "hinge")


@dataclass
class SweepResult:
    """Everything a finished sweep produced (what the output layer writes).

    Attributes
    ----------
    case : Case
    out_dir : Path
    points : list of dict
        One row per grid point, grid order, keys :data:`POINT_COLUMNS`; None for missing
        numbers (never NaN).
    exponents : list of dict
        Every characteristic exponent of every point, keys :func:`exponent_columns`.
    boundaries : list of BoundaryCurve
        Empty unless p and ω_ζ are both swept.
    plane_axes : tuple of str or None
        ``("p", "omega_zeta")`` when both are swept.
    panels : list of str
        Swept keys that split panels (``blades`` and/or ``hinge``).
    counts : dict
        Points per status.
    timings : dict
        ``total_s``, ``points_s``, ``boundary_s``.
    resumed : int
        Points read back from the journal instead of computed.
    workers : int
    notes : list of str
        Facts a reader of the results should know (e.g. single-blade computation of
        multi-blade rotors, boundary vertices dropped).
    """

    case: Case
    out_dir: Path
    points: list[dict[str, Any]]
    exponents: list[dict[str, Any]]
    boundaries: list[BoundaryCurve]
    plane_axes: tuple[str, str] | None
    panels: list[str]
    counts: dict[str, int]
    timings: dict[str, float]
    resumed: int
    workers: int
    notes: list[str] = field(default_factory=list)


def exponent_columns(case: Case) -> list[str]:
    """Columns of ``exponents`` for a case: index, the swept keys, real, imag, modulus."""
    return ["index", *case.swept(), "real", "imag", "modulus"]


def run_sweep(
    case: Case,
    out_dir: Path,
    *,
    workers: int = 2,
    progress: Callable[[int, int], None] | None = None,
) -> SweepResult:
    """Compute (or finish) a sweep in ``out_dir``.

    Parameters
    ----------
    case : Case
        The sweep.
    out_dir : Path
        Output folder; created if needed. Holds ``journal.jsonl`` and, while running,
        ``.lock``.
    workers : int
        Worker processes (1: everything in this process).
    progress : callable, optional
        ``progress(done, total)``, called in this process: once at the start (with the
        points resumed from the journal) and after each batch of results.

    Returns
    -------
    SweepResult

    Raises
    ------
    LockError
        Another live run uses ``out_dir``.
    JournalError
        ``out_dir`` holds the journal of a different case.
    KeyboardInterrupt
        Re-raised after the journal is flushed and the lock released; rerunning the
        same command resumes.
    """
    check_workers(workers)
    started = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    grid = grid_points(case)
    total = len(grid)
    entries: dict[int, dict[str, Any]] = {}
    resumed = 0

    with RunLock(out_dir):
        header = {"points": total, "case": _relevant(case)}
        journal, previous = Journal.open(out_dir, case.digest(), header)
        try:
            for entry in previous:
                index = _check_entry(entry, grid, journal.path)
                entries.setdefault(index, entry)
            resumed = len(entries)
            if progress is not None:
                progress(resumed, total)
            missing = [(i, grid[i]) for i in range(total) if i not in entries]
            args = (case.method, case.tol, dict(case.options), case.full_mbc)
            for batch in stream(evaluate_items, missing, args, workers=workers, vectorized=True):
                journal.append(batch)
                journal.sync()
                for entry in batch:
                    entries[entry["index"]] = entry
                if progress is not None:
                    progress(len(entries), total)
        finally:
            # Also on KeyboardInterrupt: what arrived is on disk, the lock is released
            # by the enclosing block, and the exception goes on to the caller.
            journal.close()
        points_done = time.perf_counter()

        points = [entries[i]["row"] for i in range(total)]
        boundaries, stats = find_boundaries(case, points, workers=workers)
        finished = time.perf_counter()

    swept = case.swept()
    exponents = [
        {
            "index": i,
            **{k: points[i][k] for k in swept},
            "real": e[0],
            "imag": e[1],
            "modulus": e[2],
        }
        for i in range(total)
        for e in entries[i]["exponents"]
    ]
    counts = dict.fromkeys(STATUSES, 0)
    for row in points:
        counts[row["status"]] = counts.get(row["status"], 0) + 1
    return SweepResult(
        case=case,
        out_dir=out_dir,
        points=points,
        exponents=exponents,
        boundaries=boundaries,
        plane_axes=plane_axes(case),
        panels=[k for k in swept if k in PANEL_KEYS],
        counts=counts,
        timings={
            "total_s": finished - started,
            "points_s": points_done - started,
            "boundary_s": finished - points_done,
        },
        resumed=resumed,
        workers=workers,
        notes=_notes(case, stats),
    )


def _relevant(case: Case) -> dict[str, Any]:
    resolved = case.resolved()
    return {"parameters": resolved["parameters"], "solver": resolved["solver"]}


def _check_entry(entry: dict[str, Any], grid: list[dict[str, Any]], path: Path) -> int:
    """The grid index of a journal entry; refuses entries that do not fit the grid."""
    index = entry.get("index")
    row = entry.get("row")
    if not (
        isinstance(index, int)
        and 0 <= index < len(grid)
        and isinstance(row, dict)
        and isinstance(entry.get("exponents"), list)
        and set(POINT_COLUMNS) <= set(row)
        and all(row[k] == grid[index][k] for k in PARAMETER_COLUMNS)
    ):
        raise JournalError(
            f"{path}: entry for point {index!r} does not match this case's grid; choose "
            "another --out or delete the folder to start over"
        )
    return index


def _notes(case: Case, stats: dict[str, int]) -> list[str]:
    notes = []
    if not case.full_mbc and any(b >= 2 for b in case.parameters["blades"]):
        notes.append(
            "rotors with b >= 2 blades were computed as a single blade (full_mbc: false): "
            "identical uncoupled blades have the single blade's multipliers, each b times"
        )
    if stats.get("dropped"):
        notes.append(
            f"{stats['dropped']} of {stats['vertices']} boundary vertices could not be "
            "refined onto max real exponent = 0 and were dropped"
        )
    return notes
