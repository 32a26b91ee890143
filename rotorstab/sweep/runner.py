"""Run a sweep: every grid point through the workers, journaled, then the boundaries.

:func:`run_sweep` is the one entry point. It locks the output folder, reads back
what an earlier run of the same case finished (the journal), computes the missing
points in batches on the worker pool (loky processes, or a dask cluster), appends each
result to the journal as it arrives, and, when p and ω_ζ are both swept, refines the
stability boundaries. The numbers do not depend on the worker count, backend or
batching: each point is computed the same way (single-threaded BLAS) and the rows are
put back in grid order.

Memory does not grow with the rows: results go to the journal and stay there. The
sweep keeps only a few numpy arrays over the grid (:class:`~rotorstab.sweep.store.
ResultStore`: ~19 bytes a point), and :attr:`SweepResult.points` / ``exponents`` are
lazy sequences that read the journal back in grid order when iterated.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rotorstab.sweep.approximate import approximation_notes
from rotorstab.sweep.boundary import BoundaryCurve, find_boundaries, plane_axes
from rotorstab.sweep.cache import PointCache, cache_path, cached_batches, set_aside_other_case
from rotorstab.sweep.case import Case
from rotorstab.sweep.folder import RunLock, prepare_output_dir
from rotorstab.sweep.journal import JOURNAL_NAME, Journal, JournalError
from rotorstab.sweep.lazygrid import Grid
from rotorstab.sweep.packed import evaluate_packed
from rotorstab.sweep.point import (
    PARAMETER_COLUMNS,
    POINT_COLUMNS,
    _failed,
    empty_row,
    evaluate_point,
)
from rotorstab.sweep.refined import RefinedPoints, refine_groups, refinement_notes
from rotorstab.sweep.store import STATUS_CODES, ExponentRows, PointRows, ResultStore
from rotorstab.sweep.workers import backend_session, check_backend, check_workers, stream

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
EXPONENT_COLUMNS: list[str] = [
    "index", "real", "imag", "modulus", "frequency", "damping_ratio", "mode",
]  # fmt: skip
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
    points : sequence of dict
        One row per grid point, grid order, keys :data:`POINT_COLUMNS`; None for missing
        numbers (never NaN). From :func:`run_sweep` a lazy sequence read from the
        journal (iterate it; do not make a list of a large sweep's rows).
    exponents : sequence of dict
        Every characteristic exponent of every point, keys :func:`exponent_columns`
        (lazy like ``points``).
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
    store : ResultStore or None
        The per-point arrays behind the lazy ``points`` (None for a hand-built result).
    backend : str
        ``"loky"`` or ``"dask"``.
    """

    case: Case
    out_dir: Path
    points: Sequence[dict[str, Any]]
    exponents: Sequence[dict[str, Any]]
    boundaries: list[BoundaryCurve]
    plane_axes: tuple[str, str] | None
    panels: list[str]
    counts: dict[str, int]
    timings: dict[str, float]
    resumed: int
    workers: int
    notes: list[str] = field(default_factory=list)
    store: ResultStore | None = None
    backend: str = "loky"
    #: Adaptive refinement (:mod:`rotorstab.sweep.refine`): its summary for run.json,
    #: the refined points (journal entries beyond the grid), the unstable regions of
    #: the boundary planes and the crossings of 1-D sweeps.
    refinement: dict[str, Any] = field(default_factory=dict)
    refined: RefinedPoints | None = None
    regions: list[Any] = field(default_factory=list)
    crossings: list[Any] = field(default_factory=list)
    #: Points (grid and refined) taken from the point cache (:mod:`rotorstab.sweep.cache`).
    cached: int = 0

    def columns(self, keys: Sequence[str]) -> dict[str, np.ndarray]:
        """Per-point arrays for plotting, without a list of rows.

        Keys ``index``, ``keys``, ``max_real_exponent`` (NaN where missing) and
        ``status``: from the store when there is one (no journal read), else from one
        pass over ``points``.
        """
        if self.store is not None:
            return self.store.columns(keys)
        cols: dict[str, list[Any]] = {k: [] for k in ("index", *keys, "max_real_exponent")}
        cols["status"] = []
        for row in self.points:
            for key in ("index", *keys, "status"):
                cols[key].append(row[key])
            value = row.get("max_real_exponent")
            cols["max_real_exponent"].append(np.nan if value is None else float(value))
        out = {}
        for key, values in cols.items():
            if key == "max_real_exponent":
                out[key] = np.array(values, dtype=float)
            elif key == "index":
                out[key] = np.array(values, dtype=np.int64)
            else:
                array = np.empty(len(values), dtype=object)
                array[:] = values
                out[key] = array
        return out


def exponent_columns(case: Case) -> list[str]:
    """Columns of ``exponents``: index, every parameter (fixed ones too), real … mode.

    A blade case (``blade:``) has its rotor speed ``rpm`` first among the parameters.
    """
    speed = ["rpm"] if getattr(case, "blade", None) is not None else []
    return ["index", *speed, *PARAMETER_COLUMNS, *EXPONENT_COLUMNS[1:]]


def run_sweep(
    case: Case,
    out_dir: Path,
    *,
    workers: int = 2,
    progress: Callable[[int, int], None] | None = None,
    backend: str = "loky",
    scheduler: str | None = None,
    lock: RunLock | None = None,
    cache: bool = False,
) -> SweepResult:
    """Compute (or finish) a sweep in ``out_dir``.

    Parameters
    ----------
    case : Case
        The sweep.
    out_dir : Path
        Output folder; created if needed. Holds ``journal.bin`` and, while running,
        ``.lock``.
    workers : int
        Worker processes (1: everything in this process; with ``backend="dask"`` and
        no ``scheduler``, the LocalCluster's worker processes).
    progress : callable, optional
        ``progress(done, total)``, called in this process: once at the start (with the
        points resumed from the journal) and after each batch of results.
    backend : str
        ``"loky"`` (local worker processes, the default) or ``"dask"``.
    scheduler : str, optional
        With ``backend="dask"``: address of a running scheduler (``tcp://host:8786``);
        without it a LocalCluster is started (``workers`` processes, one thread each).
    lock : RunLock, optional
        The folder's lock, already held by the caller, who keeps the folder locked past
        the sweep (the CLI, while it writes the output files). Default: taken here and
        released on return.
    cache : bool
        Reuse points from the point cache and store the computed ones there
        (:mod:`rotorstab.sweep.cache`; the CLI's default). With it, a journal of
        another case that a cached run wrote is replaced instead of refused.

    Returns
    -------
    SweepResult

    Raises
    ------
    LockError
        Another live run uses ``out_dir``.
    JournalError
        ``out_dir`` holds the journal of a different case.
    ConfigError
        An unknown backend, or dask not installed / its scheduler unreachable.
    KeyboardInterrupt
        Re-raised after the journal is flushed and the lock released; rerunning the
        same command resumes.
    """
    check_workers(workers)
    check_backend(backend, scheduler)
    started = time.perf_counter()
    # An unusable folder (a path through a file, no write permission, a full disk)
    # fails here, before any work, for library callers as for the CLI.
    out_dir = prepare_output_dir(out_dir)
    grid = Grid(case)
    total = len(grid)
    swept = case.swept()
    store = ResultStore(out_dir / JOURNAL_NAME, grid, swept)
    refined = RefinedPoints(total)

    def on_entry(entry: dict[str, Any], offset: int) -> None:
        if refined.is_refined(entry):
            refined.record(entry, offset)
            return
        _check_entry(entry, grid, store.path)
        if store.record(entry, offset):
            refined.note(entry)

    if lock is not None and not (lock.held and lock.path.parent.resolve() == out_dir.resolve()):
        raise ValueError(f"lock must be a held RunLock of {out_dir}")
    owned = contextlib.nullcontext() if lock is not None else RunLock(out_dir)
    replaced = False
    with (
        owned,
        backend_session(backend, workers, scheduler),
        _open_cache(case, out_dir, cache) as points_cache,
    ):
        header = {"points": total, "case": _relevant(case)}
        if points_cache is not None:
            header["cache"] = str(points_cache.path.resolve())
            replaced = set_aside_other_case(out_dir, case.digest(), header["cache"])
        journal = Journal.open_streaming(out_dir, case.digest(), header, on_entry)
        store.identity = journal.identity
        resumed = store.done
        try:
            if progress is not None:
                progress(resumed, total)
            args = (case.method, case.tol, dict(case.options), case.full_mbc)
            dead = functools.partial(_dead_entry, method=case.method)

            # The workers encode what they compute (journal records, cache keys).
            prefix = points_cache.prefix if points_cache is not None else None

            def compute_grid(indices: np.ndarray) -> Any:
                return stream(
                    evaluate_packed, _Items(indices, grid), (*args, prefix), workers=workers,
                    vectorized=True, backend=backend, dead=dead, heavy=case.full_mbc,
                )  # fmt: skip

            for batch in cached_batches(
                points_cache, store.missing(), grid.__getitem__, compute_grid
            ):
                offsets = journal.append(batch)
                journal.sync()
                _record(batch, offsets, store, refined)
                if progress is not None:
                    progress(store.done, total)
            points_done = time.perf_counter()
            values = np.where(store.status == STATUS_CODES["failed"], np.nan, store.max_real)
            compute = functools.partial(
                _compute_refined, journal=journal, refined=refined, args=args,
                workers=workers, backend=backend, dead=dead, cache=points_cache,
            )  # fmt: skip
            # Refined and traced a group of planes at a time (bounded memory); the
            # boundary's root finding journals nothing.
            refinement: dict[str, Any] = {}
            boundaries: list[BoundaryCurve] = []
            stats: dict[str, Any] = {}
            trace_s = 0.0
            for meshes in refine_groups(case, values, refined, compute, refinement):
                traced = time.perf_counter()
                curves, found = find_boundaries(
                    case, workers=workers, backend=backend, meshes=meshes
                )
                for curve in curves:
                    curve.curve += len(boundaries)
                boundaries += curves
                for key, value in found.items():
                    stats[key] = stats.get(key, [] if isinstance(value, list) else 0) + value
                trace_s += time.perf_counter() - traced
        finally:
            # Also on KeyboardInterrupt: what arrived is on disk, the lock is released
            # by the enclosing block, and the exception goes on to the caller.
            journal.close()
        finished = time.perf_counter()
        refined_done = finished - trace_s
        if stats.get("crossings"):
            refinement["crossings"] = [dataclasses.asdict(c) for c in stats["crossings"]]

    return SweepResult(
        case=case,
        out_dir=out_dir,
        points=PointRows(store),
        exponents=ExponentRows(store),
        boundaries=boundaries,
        plane_axes=plane_axes(case),
        panels=[k for k in swept if k in PANEL_KEYS],
        counts=store.counts(),
        timings={
            "total_s": finished - started,
            "points_s": points_done - started,
            "refine_s": refined_done - points_done,
            "boundary_s": finished - refined_done,
        },
        resumed=resumed,
        workers=workers,
        notes=_notes(case, stats) + refinement_notes(refinement, stats) + _cache_notes(replaced),
        store=store,
        backend=backend,
        refinement=refinement,
        refined=refined,
        regions=stats.get("regions", []),
        crossings=stats.get("crossings", []),
        cached=points_cache.hits if points_cache is not None else 0,
    )


def _record(
    batch: Sequence[dict[str, Any]], offsets: list[int], store: ResultStore,
    refined: RefinedPoints,
) -> None:  # fmt: skip
    """Note a journaled batch of grid entries in the store and the refinement's view."""
    summary = getattr(batch, "summary", None)  # made by the worker (sweep/packed.py)
    if summary is not None and len(np.unique(summary["index"])) == len(summary):
        taken = store.record_summary(summary, offsets)
        refined.note_many(summary["index"][taken], summary["distance"][taken])
        return
    for entry, offset in zip(batch, offsets, strict=True):
        if store.record(entry, offset):
            refined.note(entry)


@contextlib.contextmanager
def _open_cache(case: Case, out_dir: Path, enabled: bool) -> Any:
    """The sweep's :class:`PointCache` (None when disabled), closed at the end."""
    if not enabled:
        yield None
        return
    with PointCache(
        cache_path(out_dir), case.method, case.tol, dict(case.options), case.full_mbc
    ) as points_cache:
        yield points_cache


def _compute_refined(
    items: list[tuple[int, dict[str, Any]]],
    *,
    journal: Journal,
    refined: RefinedPoints,
    args: tuple,
    workers: int,
    backend: str,
    dead: Callable[..., dict[str, Any]],
    cache: PointCache | None = None,
) -> list[dict[str, Any]]:
    """Compute refinement points like grid points (or take them from the cache), journaled."""
    out = []
    points = dict(items)

    prefix = cache.prefix if cache is not None else None

    def compute(indices: np.ndarray) -> Any:
        todo = [(int(i), points[int(i)]) for i in indices]
        return stream(
            evaluate_packed, todo, (*args, prefix, True), workers=workers, vectorized=True,
            backend=backend, dead=dead,
        )  # fmt: skip

    wanted = np.array([index for index, _ in items], dtype=np.int64)
    for batch in cached_batches(cache, wanted, points.__getitem__, compute):
        for entry in batch:
            entry["refined"] = True
        offsets = journal.append(batch)
        journal.sync()
        for entry, offset in zip(batch, offsets, strict=True):
            refined.record(entry, offset)
        out += batch
    return out


class _Items(Sequence[tuple[int, dict[str, Any]]]):
    """``(index, point)`` of the given grid indices, built when sliced (for stream)."""

    def __init__(self, indices: np.ndarray, grid: Grid) -> None:
        self._indices = indices
        self._grid = grid

    def __len__(self) -> int:
        return len(self._indices)

    def __getitem__(self, k: Any) -> Any:
        if isinstance(k, slice):
            return [(int(i), self._grid[int(i)]) for i in self._indices[k]]
        i = int(self._indices[k])
        return (i, self._grid[i])


def _dead_entry(item: tuple[int, dict[str, Any]], reason: str, *, method: str) -> dict[str, Any]:
    """The journal entry of a point whose worker process died under it (failed).

    Its reason starts with ``worker died``: such a row stands in for the point in this
    run, and a rerun computes the point again (see
    :attr:`~rotorstab.sweep.store.ResultStore.retry`).
    """
    index, point = item
    return {
        "index": index,
        "row": _failed(empty_row(index, point, method), reason),
        "exponents": [],
    }


def _relevant(case: Case) -> dict[str, Any]:
    resolved = case.resolved()
    return {"parameters": resolved["parameters"], "solver": resolved["solver"]}


def _check_entry(entry: dict[str, Any], grid: Sequence[dict[str, Any]], path: Path) -> int:
    """The grid index of a journal entry; refuses entries that do not fit the grid."""
    index = entry.get("index")
    row = entry.get("row")
    if not (
        isinstance(index, int)
        and 0 <= index < len(grid)
        and isinstance(row, dict)
        and isinstance(entry.get("exponents"), list)
        and set(POINT_COLUMNS) <= set(row)
        and _same_parameters(row, grid[index])
    ):
        raise JournalError(
            f"{path}: entry for point {index!r} does not match this case's grid; choose "
            "another --out or delete the folder to start over"
        )
    return index


def _same_parameters(row: dict[str, Any], point: dict[str, Any]) -> bool:
    # trim: fixed reports the thrust it produces in ct_sigma (docs/model-options.md).
    produced = point.get("trim") == "fixed"
    return all(row[k] == point[k] for k in PARAMETER_COLUMNS if not (produced and k == "ct_sigma"))


def _cache_notes(replaced: bool) -> list[str]:
    if not replaced:
        return []
    return [
        "the folder held the journal of another case (its points are in the point cache): "
        "it was replaced by this case's, and its points were reused where they fit"
    ]


def _notes(case: Case, stats: dict[str, int]) -> list[str]:
    notes = approximation_notes(case)
    uniform = "uniform" in case.parameters.get("inflow", ["uniform"])  # pitt-peters: coupled
    if not case.full_mbc and uniform and any(b >= 2 for b in case.parameters["blades"]):
        notes.append(
            "rotors with b >= 2 blades and uniform inflow were computed as a single blade "
            "(full_mbc: false): identical uncoupled blades have the single blade's "
            "multipliers, each b times"
        )
    if stats.get("dropped"):
        notes.append(
            f"{stats['dropped']} of {stats['vertices']} boundary vertices could not be "
            "refined onto max real exponent = 0 and were dropped"
        )
    return notes
