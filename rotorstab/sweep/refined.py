"""Refinement inside a sweep: meshes from the grid, refined points journaled like grid points.

:func:`build_meshes` cuts a finished grid into the meshes that
:func:`~rotorstab.sweep.refine.refine_meshes` refines: every plane of the boundary
axes (``output.plane``, default ω_ζ across and p up) when both are swept, else every
line of the last swept continuous key. :class:`RefinedPoints` keeps what refinement
needs of every point — the lock-in distance of the grid points (from their exponents,
as they arrive) and, for the refined points, where their journal entries are.

A refined point is computed by the same batch evaluator as a grid point and appended
to the same journal, as ``{"index": N + k, "row": ..., "exponents": ..., "refined":
true}`` with N the grid size and k its place in the refinement's (deterministic)
sequence of requests. A resumed run repeats the sequence and finds the points by
their parameters, so it computes only what is missing, mid-refinement too.
"""

from __future__ import annotations

import array
import ctypes
import functools
import hashlib
import itertools
import math
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from rotorstab.model import CONTROLS, PARAMETERS
from rotorstab.sweep.case import Case
from rotorstab.sweep.lazygrid import Grid
from rotorstab.sweep.point import MODEL_KEYS, PARAMETER_COLUMNS
from rotorstab.sweep.records import entries_of
from rotorstab.sweep.refine import Axis, Mesh, Node, lockin_distance, refine_meshes

__all__ = [
    "DISCRETE_KEYS",
    "RefinedPoints",
    "build_meshes",
    "entry_distance",
    "identity_key",
    "iter_meshes",
    "mesh_axes",
    "point_identity",
    "refine_groups",
]

#: Swept keys that cannot be refined (no values between two of theirs): the integer and
#: categorical parameters (blades, hinge, inertia, trim, ...).
DISCRETE_KEYS = tuple(k for k, spec in PARAMETERS.items() if spec.kind != "float")
#: Refined points allowed, per grid point of the refined meshes (and at least 10⁴).
BUDGET_PER_POINT = 4


def point_identity(values: dict[str, Any]) -> tuple:
    """What tells two points apart: the input columns, and the controls of a fixed trim.

    ``values`` is a grid point or a journal row (whose controls are, for a moment trim,
    the trim's outputs, and then not part of what was asked for).
    """
    key = tuple(values.get(k) for k in PARAMETER_COLUMNS)
    if values.get("trim") == "fixed":
        key += tuple(values.get(k) for k in CONTROLS)
    return key


def identity_key(identity: tuple) -> bytes:
    """A 16-byte digest of a :func:`point_identity`, equal exactly when the tuples are.

    What :class:`RefinedPoints` keeps of each refined point (a 10⁶-point map may have
    10⁵ of them: their identity tuples of Python objects took ~1.5 kB each). Numbers
    are compared as the tuples compare them (``1 == 1.0``, ``-0.0 == 0.0``), the rest by
    type and value; BLAKE2b-128 makes a collision of two different points negligible.
    """
    parts = [
        repr(float(v) + 0.0) if isinstance(v, int | float) else f"{type(v).__name__}:{v!r}"
        for v in identity
    ]
    return hashlib.blake2b("\x1f".join(parts).encode(), digest_size=16).digest()


def boundary_plane(case: Case) -> tuple[str, str] | None:
    """(x, y) of the boundary plane when both are swept: ``output.plane`` or (ω_ζ, p)."""
    x, y = getattr(case, "plane", None) or ("omega_zeta", "p")
    swept = case.swept()
    return (x, y) if x in swept and y in swept else None


def mesh_axes(case: Case) -> list[str]:
    """The keys refined: the boundary plane (x, y), else the last swept continuous key."""
    plane = boundary_plane(case)
    if plane is not None:
        return list(plane)
    continuous = [k for k in case.swept() if k not in DISCRETE_KEYS]
    if "rpm" in continuous:  # a blade case (sweep/blade_case.py): along its rotor speed
        return ["rpm"]
    return continuous[-1:]


def entry_distance(entry: dict[str, Any]) -> float:
    """The lock-in distance of a journal entry (NaN in hover: no lock-in at μ = 0).

    In hover the rotor's equations have constant coefficients, and a multiplier pair
    passes ±1 without meeting; the single-blade exponents are per rev on the
    principal branch (fundamental 1 per rev), as are those of the multi-blade system
    over its 2π period.
    """
    row = entry["row"]
    if row.get("mu") == 0 or row.get("status") == "failed":
        return math.nan
    return lockin_distance(entry["exponents"])


class RefinedPoints:
    """The refinement's view of a sweep's journal.

    Parameters
    ----------
    total : int
        Grid points N; refined entries have indices ≥ N.

    Attributes
    ----------
    grid_dist : ndarray, shape (N,)
        Lock-in distance of each grid point (NaN: none, or not computed).
    known : dict
        :func:`identity_key` of a refined point's :func:`point_identity` → its place
        in the flat arrays that :meth:`lookup` reads (a 10⁶-point map has ~2·10⁵
        refined points: a tuple of four numbers each took ~0.2 kB more).
    used : array of int64
        Indices of the refined points this run's refinement asked for, in order.
    """

    def __init__(self, total: int) -> None:
        self.total = total
        self.grid_dist = np.full(total, np.nan)
        self.known: dict[bytes, int] = {}
        self.taken: set[int] = set()
        self.used = array.array("q")
        # Per known point, in the order recorded: index, journal offset, ν, distance.
        self._index, self._offset = array.array("q"), array.array("q")
        self._nu, self._dist = array.array("d"), array.array("d")
        self._sequence = 0

    @staticmethod
    def is_refined(entry: dict[str, Any]) -> bool:
        """Whether a journal entry is a refined point's."""
        return entry.get("refined") is True

    def note(self, entry: dict[str, Any]) -> None:
        """Record a grid entry's lock-in distance."""
        self.grid_dist[entry["index"]] = entry_distance(entry)

    def note_many(self, indices: np.ndarray, distances: np.ndarray) -> None:
        """:meth:`note` of grid points ``indices``, their lock-in ``distances`` known."""
        self.grid_dist[indices] = distances

    def record(self, entry: dict[str, Any], offset: int) -> None:
        """Record a refined entry (the first one of a point wins)."""
        index, row = entry.get("index"), entry.get("row")
        if not (isinstance(index, int) and index >= self.total and isinstance(row, dict)):
            raise ValueError(f"refined entry {index!r} does not fit a grid of {self.total}")
        key = identity_key(point_identity(row))
        if key in self.known:
            return
        value = row.get("max_real_exponent")
        nu = math.nan if value is None or row.get("status") == "failed" else float(value)
        self.known[key] = len(self._index)
        self._index.append(index)
        self._offset.append(offset)
        self._nu.append(nu)
        self._dist.append(entry_distance(entry))
        self.taken.add(index)

    def lookup(self, key: bytes) -> tuple[int, int, float, float]:
        """``(index, offset, nu, dist)`` of the known point of :func:`identity_key` ``key``."""
        k = self.known[key]
        return self._index[k], self._offset[k], self._nu[k], self._dist[k]

    def next_index(self) -> int:
        """The index of the next refinement request (N + its place in the sequence)."""
        index = self.total + self._sequence
        self._sequence += 1
        if index in self.taken:  # another refinement (other settings) used it
            index = max(self.taken) + 1
        self.taken.add(index)
        return index

    def skip(self) -> None:
        """A request found in the journal: its place in the sequence is used."""
        self._sequence += 1

    def offsets(self) -> np.ndarray:
        """Journal offsets of the refined points used, by index (int64)."""
        used = np.sort(np.frombuffer(self.used, dtype=np.int64))
        index = np.frombuffer(self._index, dtype=np.int64)[::-1]  # the last of an index wins
        offset = np.frombuffer(self._offset, dtype=np.int64)[::-1]
        indices, first = np.unique(index, return_index=True)
        at = np.searchsorted(indices, used)
        found = at < indices.size
        found[found] = indices[at[found]] == used[found]
        if not found.all():
            raise KeyError(int(used[~found][0]))
        return offset[first[at]].astype(np.int64)

    def entries(self, path: Any) -> Iterator[dict[str, Any]]:
        """The journal entries of the refined points used, by index (read from disk)."""
        if not self.used:
            return
        with open(path, "rb") as fh:
            yield from entries_of(fh, self.offsets().tolist())


def _grid_axes(case: Case, keys: list[str]) -> list[tuple[np.ndarray, np.ndarray]]:
    """(order, sorted values) of each key's value list."""
    out = []
    for key in keys:
        values = np.asarray(case.parameters[key], dtype=float)
        order = np.argsort(values, kind="stable")
        out.append((order, values[order]))
    return out


def build_meshes(case: Case, nu: np.ndarray, dist: np.ndarray, resolution: float) -> list[Mesh]:
    """One mesh per combination of the other swept keys (see :func:`iter_meshes`)."""
    return list(iter_meshes(case, nu, dist, resolution))


def iter_meshes(case: Case, nu: np.ndarray, dist: np.ndarray, resolution: float) -> Iterator[Mesh]:
    """One mesh per combination of the other swept keys, over the grid's ν and distance.

    Parameters
    ----------
    case : Case
    nu, dist : ndarray, shape (N,)
        ν (NaN where failed) and lock-in distance of every grid point, grid order.
    resolution : float
        Finest cell relative to each axis range (sets the lattice depth).
    """
    keys = mesh_axes(case)
    if not keys:
        return
    grid = Grid(case)
    nu_all = np.asarray(nu, dtype=float).reshape(grid.shape)
    dist_all = np.asarray(dist, dtype=float).reshape(grid.shape)
    sorted_axes = _grid_axes(case, keys)
    axes = [Axis.over(k, v, resolution) for k, (_, v) in zip(keys, sorted_axes, strict=True)]
    others = [k for k in case.swept() if k not in keys]
    for combo_at in itertools.product(*(range(len(case.parameters[k])) for k in others)):
        at = dict(zip(others, combo_at, strict=True))
        fixed = {k: case.parameters[k][j] for k, j in at.items()}
        # Axis 0 (x) last, so that the slice is (ny, nx).
        index = []
        for k in grid.keys:
            if k == keys[0]:
                index.append(sorted_axes[0][0][None, :] if len(keys) == 2 else sorted_axes[0][0])
            elif len(keys) == 2 and k == keys[1]:
                index.append(sorted_axes[1][0][:, None])
            else:
                index.append(at.get(k, 0))
        sel = tuple(index)
        base = {
            k: case.parameters[k][at.get(k, 0)]
            for k in MODEL_KEYS
            if k in case.parameters and k not in keys
        }
        derive = case.blade.derive if getattr(case, "blade", None) is not None else None
        yield Mesh(axes, fixed, nu_all[sel], dist_all[sel], base=base, derive=derive)


#: Grid nodes refined and traced together (bounds the memory of the meshes: their
#: samples are Python objects, ~1 kB a node).
GROUP_NODES = 100_000


def refine_groups(
    case: Case,
    nu: np.ndarray,
    refined: RefinedPoints,
    compute: Callable[[list[tuple[int, dict[str, Any]]]], list[dict[str, Any]]],
    summary: dict[str, Any],
) -> Iterator[list[Mesh]]:
    """Refine a finished grid, a group of meshes at a time; yields each refined group.

    Parameters
    ----------
    case : Case
        With ``refine`` (``"auto"`` or ``"off"``) and ``resolution``.
    nu : ndarray, shape (N,)
        ν of every grid point, NaN where failed.
    refined : RefinedPoints
        Distances of the grid points and the refined points already journaled.
    compute : callable
        ``compute([(index, point), ...]) -> entries`` (in any order) for the points
        not in the journal yet.
    summary : dict
        Filled in for run.json: ``mode``, ``resolution``, ``added``, ``computed``,
        ``levels``, ``limited`` (flagged cells left at the resolution limit),
        ``budget`` (stopped by the point budget), ``finest`` (smallest cell width per
        axis key) and ``finest_relative``.

    Yields
    ------
    list of Mesh
        Refined in place (``refine: off``: just the grid), at most about
        :data:`GROUP_NODES` grid nodes at a time, in mesh order; the list is emptied
        when the next group is asked for (keep what you need of a group before).
    """
    mode = getattr(case, "refine", "auto")
    resolution = float(getattr(case, "resolution", None) or 1e-3)
    summary.update(mode=mode, resolution=resolution, added=0, computed=0)
    counts = {"computed": 0}

    def evaluate(requests: list[tuple[Mesh, Node]]) -> list[tuple[float, float]]:
        out: list[tuple[float, float] | None] = [None] * len(requests)
        todo: list[tuple[int, dict[str, Any]]] = []
        where: dict[int, int] = {}
        for position, (mesh, node) in enumerate(requests):
            point = mesh.point(node)
            key = identity_key(point_identity(point))
            if key in refined.known:
                refined.skip()
                index, _, value, dist = refined.lookup(key)
                out[position] = (value, dist)
            else:
                index = refined.next_index()
                todo.append((index, point))
                where[index] = position
            refined.used.append(index)
        for entry in compute(todo) if todo else []:
            row = entry["row"]
            value = row.get("max_real_exponent")
            bad = value is None or row.get("status") == "failed"
            out[where[entry["index"]]] = (math.nan if bad else float(value), entry_distance(entry))
        counts["computed"] += len(todo)
        return [v if v is not None else (math.nan, math.nan) for v in out]

    finest: dict[str, float] = {}
    spans: dict[str, float] = {}
    levels = limited = added = 0
    budget_hit = False
    group: list[Mesh] = []
    nodes = 0
    meshes = iter_meshes(case, nu, refined.grid_dist, resolution)
    for mesh in itertools.chain(meshes, [None]):
        if mesh is not None:
            group.append(mesh)
            nodes += len(mesh.nu)
            if nodes < GROUP_NODES:
                continue
        if not group:
            break
        if mode != "off":
            budget = max(10_000, BUDGET_PER_POINT * nodes)
            added += refine_meshes(group, evaluate, resolution=resolution, budget=budget)
            for m in group:
                for a, axis in enumerate(m.axes):
                    finest[axis.key] = min(finest.get(axis.key, math.inf), m.stats.finest[a])
                    spans[axis.key] = axis.span
                levels = max(levels, m.stats.levels)
                limited += m.stats.limited
                budget_hit |= m.stats.budget
        yield group
        # Emptied, not replaced: the caller's reference to the traced group goes too, so
        # that two groups' meshes (~1 kB a node) are never held at once.
        group.clear()
        nodes = 0
        release_free_memory()
    if mode != "off" and finest:
        summary.update(
            added=added,
            computed=counts["computed"],
            levels=levels,
            limited=limited,
            budget=budget_hit,
            finest=finest,
            finest_relative={k: (v / spans[k] if spans[k] else None) for k, v in finest.items()},
        )


@functools.cache
def _malloc_trim() -> Callable[[int], int] | None:
    try:
        return ctypes.CDLL(None).malloc_trim  # glibc
    except (OSError, AttributeError):
        return None


def release_free_memory() -> None:
    """Hand the C heap's free pages back to the system (glibc's ``malloc_trim``).

    A traced group's meshes and the refinement's arrays are freed, but glibc keeps most
    of their pages: the process would stay at its largest group's size, and so would the
    child forked from it to draw the figures. Elsewhere (no glibc) nothing is done.
    """
    trim = _malloc_trim()
    if trim is not None:
        trim(0)


def refinement_notes(summary: dict[str, Any], stats: dict[str, Any]) -> list[str]:
    """What a reader of the results should know about the refinement."""
    notes = []
    if summary.get("added"):
        finest = ", ".join(f"{k} {v:.3g}" for k, v in summary.get("finest", {}).items())
        notes.append(
            f"refinement added {summary['added']} points between grid points "
            f"({summary['computed']} computed now); finest cell {finest}"
        )
    if summary.get("limited"):
        notes.append(
            f"refinement stopped at the resolution limit ({summary['resolution']:g} of each "
            f"axis range) in {summary['limited']} cells: a band narrower than that may be missed"
        )
    if summary.get("budget"):
        notes.append("refinement stopped at its point budget: the map may miss narrow bands")
    for crossing in stats.get("crossings", []):
        where = ", ".join(f"{k} = {v}" for k, v in crossing.fixed.items())
        notes.append(
            f"max real exponent crosses 0 at {crossing.key} = {crossing.value:.10g} "
            f"({crossing.direction}{'; ' + where if where else ''})"
        )
    return notes


def point_rows(result: Any) -> Iterator[dict[str, Any]]:
    """Rows of points.csv: the grid rows (``refined`` false), then the refined points."""
    for row in result.points:
        yield {**row, "refined": False}
    refined = getattr(result, "refined", None)
    if refined is not None:
        for entry in refined.entries(_journal_path(result)):
            yield {**entry["row"], "refined": True}


def exponent_rows(result: Any, keys: list[str]) -> Iterator[dict[str, Any]]:
    """Rows of exponents.csv: the grid points', then the refined points' (by index).

    ``keys``: the parameter columns each row carries (every parameter, fixed ones too).
    """
    yield from result.exponents
    refined = getattr(result, "refined", None)
    if refined is not None:
        for entry in refined.entries(_journal_path(result)):
            row = entry["row"]
            speed = {"rpm": row["rpm"]} if "rpm" in row else {}  # a blade case's speed
            fixed = {**speed, **{k: row.get(k) for k in keys}}
            for real, imag, modulus, frequency, damping_ratio, mode, _ in entry["exponents"]:
                yield {
                    "index": entry["index"], **fixed, "real": real, "imag": imag,
                    "modulus": modulus, "frequency": frequency,
                    "damping_ratio": damping_ratio, "mode": mode,
                }  # fmt: skip


def _journal_path(result: Any) -> Any:
    """The journal the result's refined points are in."""
    store = getattr(result, "store", None)
    if store is not None:
        return store.path
    from rotorstab.sweep.journal import JOURNAL_NAME

    return result.out_dir / JOURNAL_NAME
