"""Stability boundaries: ν = 0 traced on the (refined) samples, put on the model's zero.

The samples of every mesh (:mod:`rotorstab.sweep.refine`: the grid nodes of one plane
and the points refinement added) are contoured cell by cell. A leaf cell is a
rectangle whose boundary holds its corners and the samples of finer neighbouring
cells on its sides (so that both cells of a shared side see the same samples);
between two consecutive samples of opposite verdict (ν ≥ 0 unstable) its side crosses
ν = 0, and each maximal run of unstable samples around the cell is joined from the
crossing where it begins to the one where it ends (unstable regions touching at a
saddle stay apart). The joined crossings chain into curves: a curve that closes is
drawn closed, so every band enclosed in the plane is its own closed curve. The
unstable part of each cell (its unstable samples and the crossings) is the shading.

Every crossing lies on a side along one axis, which brackets a root of the model's ν;
it is moved onto it by a bracketing root-finder (Illinois) that advances all sides
together, each round one batched evaluation of the model, at a tolerance of at most
:data:`REFINE_TOL`, until ``|ν| <= RESIDUAL_LIMIT``. Crossings that cannot be refined
(the bracket does not hold at the refinement tolerance, an evaluation fails, or ``|ν|``
stays above the limit) are **dropped** from the curves (the shading keeps their
interpolated place): every reported point is a refined one. Cells with a failed
sample are left out, so no curve crosses a failed point.

On a 1-D mesh (one swept continuous key) the crossings are found the same way and
reported as :class:`Crossing`.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rotorstab.sweep.batch import max_real_exponents_items
from rotorstab.sweep.case import Case
from rotorstab.sweep.point import _NUMERICAL_FAILURES, max_real_exponent_at
from rotorstab.sweep.refine import Mesh, Node
from rotorstab.sweep.refined import RefinedPoints, boundary_plane, build_meshes
from rotorstab.sweep.regions import PlaneRegions, Region, RegionsBuilder
from rotorstab.sweep.workers import stream

__all__ = [
    "PLANE_AXES",
    "REFINE_TOL",
    "RESIDUAL_LIMIT",
    "BoundaryCurve",
    "Crossing",
    "PlaneRegions",
    "Region",
    "find_boundaries",
    "plane_axes",
    "trace",
]

#: The default plane in which boundaries are drawn (y, x): p up, ω_ζ across.
PLANE_AXES = ("p", "omega_zeta")
#: Largest tolerance used to evaluate the model during refinement.
REFINE_TOL = 1e-10
#: A refined point must satisfy |max real exponent| <= this.
RESIDUAL_LIMIT = 1e-8
#: Refinement stops early once |ν| is this small (100× inside RESIDUAL_LIMIT, and
#: well above the REFINE_TOL noise): brentq's interval criterion alone would spend
#: evaluations on digits nobody needs.
_STOP_RESIDUAL = 1e-10
_XTOL = 1e-13


@dataclass
class BoundaryCurve:
    """One piece of the curve max real exponent = 0 on one plane.

    Attributes
    ----------
    curve : int
        Id, 0, 1, 2 ... in the order planes and curves are found (deterministic).
    fixed : dict
        Values of the swept parameters other than the plane's two on this plane.
    p, omega_zeta : ndarray, shape (m,)
        Points along the curve, in order (a closed curve repeats its first point);
        in a plane without p or ω_ζ, that key's value on the plane, repeated.
    residual : ndarray, shape (m,)
        Max real exponent recomputed at each refined point (|.| <= 1e-8).
    x_key, y_key : str
        The plane's keys (``output.plane``; default ω_ζ across, p up).
    x, y : ndarray, shape (m,)
        The points in the plane's coordinates (default: ``omega_zeta``, ``p``).
    """

    curve: int
    fixed: dict[str, Any]
    p: NDArray[np.float64]
    omega_zeta: NDArray[np.float64]
    residual: NDArray[np.float64]
    x_key: str = "omega_zeta"
    y_key: str = "p"
    x: NDArray[np.float64] | None = None
    y: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        if self.x is None:
            self.x = np.asarray(self.omega_zeta if self.x_key == "omega_zeta" else self.p)
        if self.y is None:
            self.y = np.asarray(self.p if self.y_key == "p" else self.omega_zeta)

    @property
    def closed(self) -> bool:
        """Whether the curve returns to its first point (an enclosed band)."""
        return len(self.x) > 2 and self.x[0] == self.x[-1] and self.y[0] == self.y[-1]


@dataclass
class Crossing:
    """A crossing of max ν = 0 along a 1-D sweep."""

    fixed: dict[str, Any]
    key: str
    value: float
    residual: float
    direction: str  # "stable->unstable" or "unstable->stable" as the key increases


@dataclass
class _Edge:
    """A side crossed by ν = 0: the varying axis, its ends and values."""

    base: dict[str, Any]  # the full point at the low end
    axis: str  # the key that varies along the edge
    lo: float
    hi: float
    zlo: float  # value at lo, NaN where its sign is not beyond doubt
    zhi: float
    result: tuple[float, float] | None = field(default=None)  # (root, residual)
    derive: Any = None  # the mesh's point completion (a blade case's p, ω_ζ from rpm)


def plane_axes(case: Case) -> tuple[str, str] | None:
    """(y, x) of the boundary plane when both are swept (default ``("p", "omega_zeta")``)."""
    plane = boundary_plane(case)
    return None if plane is None else (plane[1], plane[0])


def find_boundaries(
    case: Case,
    points: Sequence[dict[str, Any]] | NDArray[np.float64] | None = None,
    *,
    workers: int = 1,
    max_real: Callable[..., float] = max_real_exponent_at,
    backend: str = "loky",
    meshes: list[Mesh] | None = None,
) -> tuple[list[BoundaryCurve], dict[str, Any]]:
    """Refined stability boundaries of a finished sweep.

    Parameters
    ----------
    case : Case
        The sweep (its method and options are used for refinement, its tol capped at
        :data:`REFINE_TOL`).
    points : sequence of dict, or ndarray, optional
        Rows in grid order, or just the largest real exponent of each grid point in
        grid order, NaN where the point failed; used when ``meshes`` is not given
        (the grid alone, no adaptive refinement).
    workers : int
        Worker processes for the refinement (1: in this process).
    backend : str
        ``"loky"`` or ``"dask"`` (see :func:`~rotorstab.sweep.workers.stream`).
    max_real : callable
        ``max_real(point, method, tol, options, full_mbc) -> float``, raising on
        failure; a module-level function (it is sent to the workers).
    meshes : list of Mesh, optional
        The refined meshes (:func:`~rotorstab.sweep.refined.run_refinement`).

    Returns
    -------
    curves : list of BoundaryCurve
        Empty when the plane's two keys are not both swept.
    stats : dict
        ``{"vertices", "edges", "refined", "dropped"}``, and ``"regions"`` (list of
        :class:`~rotorstab.sweep.regions.PlaneRegions`, one per plane with an unstable
        polygon) and ``"crossings"`` (list of :class:`Crossing`, 1-D sweeps).
    """
    if meshes is None:
        if points is None:
            raise ValueError("find_boundaries needs points or meshes")
        if isinstance(points, np.ndarray):
            values = np.asarray(points, dtype=float)
        else:
            values = np.array([_value(row) for row in points], dtype=float)
        if values.shape != (case.num_points(),):
            raise ValueError(f"{values.size} values for a grid of {case.num_points()} points")
        meshes = build_meshes(case, values, RefinedPoints(values.size).grid_dist, 1e-3)
    tol = min(case.tol, REFINE_TOL)
    args = (case.method, tol, dict(case.options), case.full_mbc)
    evaluate = _scalar_evaluator(max_real) if max_real is not max_real_exponent_at else None
    return trace(meshes, args, case.tol, workers=workers, evaluate=evaluate, backend=backend)


def trace(
    meshes: Sequence[Mesh],
    args: tuple,
    grid_tol: float,
    *,
    workers: int = 1,
    evaluate: Callable[..., list[float | None]] | None = None,
    backend: str = "loky",
) -> tuple[list[BoundaryCurve], dict[str, Any]]:
    """Curves, unstable regions and 1-D crossings of refined meshes (see the module doc).

    ``evaluate(points, *args) -> [ν or None]`` replaces the batched rotor evaluation
    (for tests and other systems); ``grid_tol`` is the tolerance the samples were
    computed at (a sample with |ν| ≤ 100·grid_tol is recomputed as a bracket end).
    """
    stats: dict[str, Any] = {"vertices": 0, "edges": 0, "refined": 0, "dropped": 0}
    edges: dict[tuple[int, Node, Node], _Edge] = {}
    planes = []
    for m, mesh in enumerate(meshes):
        segments, pieces = _cells(mesh)
        for a, b in sorted({e for seg in segments for e in seg}):
            if (m, a, b) not in edges:
                edges[(m, a, b)] = _edge(mesh, a, b, grid_tol)
        planes.append((mesh, segments, pieces))
    order = list(edges)
    results = _refine_edges([edges[k] for k in order], args, workers, evaluate, backend)
    for key, result in zip(order, results, strict=True):
        edges[key].result = result
    stats["edges"] = len(edges)

    curves: list[BoundaryCurve] = []
    regions: list[PlaneRegions] = []  # compact: one pair of arrays per plane
    crossings: list[Crossing] = []
    for m, (mesh, segments, pieces) in enumerate(planes):
        keys = [a.key for a in mesh.axes]
        if len(keys) == 1:
            for a, b in sorted({e for seg in segments for e in seg}):
                stats["vertices"] += 1
                edge = edges[(m, a, b)]
                if edge.result is None:
                    stats["dropped"] += 1
                    continue
                stats["refined"] += 1
                rising = mesh.nu[a] < 0 <= mesh.nu[b]
                crossings.append(
                    Crossing(dict(mesh.fixed), keys[0], edge.result[0], edge.result[1],
                             "stable->unstable" if rising else "unstable->stable")
                )  # fmt: skip
            continue
        for line in _chain(segments):
            xs, ys, res = [], [], []
            for crossing in line:
                stats["vertices"] += 1
                edge = edges[(m, *crossing)]
                if edge.result is None:
                    stats["dropped"] += 1
                    continue
                stats["refined"] += 1
                x, y = _at(mesh, crossing, edge.result[0])
                xs.append(x)
                ys.append(y)
                res.append(edge.result[1])
            if line[0] == line[-1] and xs and (xs[0], ys[0]) != (xs[-1], ys[-1]):
                xs.append(xs[0])  # a closed curve whose first crossing was dropped
                ys.append(ys[0])
                res.append(res[0])
            if xs:
                curves.append(_curve(len(curves), mesh, keys, xs, ys, res))
        shading = RegionsBuilder(mesh.fixed)
        for polygon, _ in pieces:
            px, py = [], []
            for item in polygon:
                if isinstance(item[0], tuple):  # a crossing (a, b)
                    edge = edges[(m, *item)]
                    root = edge.result[0] if edge.result is not None else _linear(mesh, *item)
                    x, y = _at(mesh, item, root)
                else:
                    x, y = mesh.coordinates(item)
                px.append(x)
                py.append(y)
            shading.add(px, py)
        packed = shading.build()
        if packed is not None:
            regions.append(packed)
    stats["regions"] = regions
    stats["crossings"] = crossings
    return curves, stats


def _curve(
    number: int, mesh: Mesh, keys: list[str], xs: list, ys: list, res: list
) -> BoundaryCurve:
    x, y = np.array(xs, dtype=float), np.array(ys, dtype=float)
    n = x.size

    def column(key: str) -> NDArray:
        if key == keys[0]:
            return x
        if key == keys[1]:
            return y
        value = mesh.fixed.get(key, mesh.base.get(key))
        return np.full(n, np.nan if value is None else float(value))

    return BoundaryCurve(
        curve=number, fixed=dict(mesh.fixed), p=column("p"), omega_zeta=column("omega_zeta"),
        residual=np.array(res, dtype=float), x_key=keys[0], y_key=keys[1], x=x, y=y,
    )  # fmt: skip


def _value(row: dict[str, Any]) -> float:
    v = row.get("max_real_exponent")
    return math.nan if v is None or row.get("status") == "failed" else float(v)


def _unstable(value: float) -> bool:
    return value >= 0


def _cells(mesh: Mesh) -> tuple[list[tuple], list[tuple]]:
    """Segments (pairs of crossings) and unstable pieces of every leaf cell.

    A crossing is a side ``(a, b)`` between consecutive samples of opposite verdict, a
    before b along the axis. A piece is ``(polygon, crossings)``, the polygon a list of
    nodes and crossings in order around the cell.
    """
    segments: list[tuple] = []
    pieces: list[tuple] = []
    if len(mesh.axes) == 1:
        line = mesh.side(0, 0, min(mesh.rows[0]), max(mesh.rows[0]))
        for a, b in itertools.pairwise(line):
            va, vb = mesh.nu[a], mesh.nu[b]
            if math.isfinite(va) and math.isfinite(vb) and _unstable(va) != _unstable(vb):
                segments.append(((a, b),))
        return segments, pieces
    sx, sy = mesh.axes[0].scale, mesh.axes[1].scale
    touched = {
        (cx, cy)
        for x, y in mesh.refined
        for cx in {x // sx, (x - 1) // sx}
        for cy in {y // sy, (y - 1) // sy}
    }
    # A grid cell no refined sample touches is decided by its corners (the grid arrays).
    nu = mesh._coarse_nu
    with np.errstate(invalid="ignore"):
        calm = np.isfinite(nu) & (nu < 0)
    calm = calm[:-1, :-1] & calm[:-1, 1:] & calm[1:, :-1] & calm[1:, 1:]
    for cell in mesh.cells:
        i0, i1, j0, j1 = cell
        coarse = (i0 // sx, j0 // sy)
        if i1 - i0 == sx and j1 - j0 == sy and coarse not in touched and calm[coarse[1], coarse[0]]:
            continue  # stable at every sample: nothing to trace or shade
        ring = mesh.boundary(cell)
        values = [mesh.nu[n] for n in ring]
        if not all(math.isfinite(v) for v in values):
            continue
        signs = [_unstable(v) for v in values]
        if all(signs):
            pieces.append((list(ring), []))
            continue
        if not any(signs):
            continue
        n = len(ring)
        start = next(k for k in range(n) if not signs[k])  # begin on a stable sample
        k = start
        for _ in range(n):
            k1 = (k + 1) % n
            if not signs[k] and signs[k1]:  # a run of unstable samples begins at k1
                enter = _side(ring[k], ring[k1])
                polygon: list[Any] = [enter]
                j = k1
                while signs[j]:
                    polygon.append(ring[j])
                    j = (j + 1) % n
                leave = _side(ring[(j - 1) % n], ring[j])
                polygon.append(leave)
                segments.append((enter, leave))
                pieces.append((polygon, [enter, leave]))
            k = k1
    return segments, pieces


def _side(a: Node, b: Node) -> tuple[Node, Node]:
    """The side between two samples, ordered along its axis."""
    return (a, b) if a < b else (b, a)


def _chain(segments: list[tuple]) -> list[list[tuple]]:
    """Join segments sharing a crossing into lines (a closed line repeats its start)."""
    links: dict[tuple, list[tuple]] = {}
    for a, b in segments:
        links.setdefault(a, []).append(b)
        links.setdefault(b, []).append(a)
    used: set[frozenset] = set()
    lines = []

    def walk(start: tuple) -> list[tuple]:
        line = [start]
        here = start
        while True:
            step = next((n for n in links[here] if frozenset((here, n)) not in used), None)
            if step is None:
                return line
            used.add(frozenset((here, step)))
            line.append(step)
            here = step
            if here == start:
                return line

    # Open lines first (from their ends), then what is left: closed loops.
    for node in sorted(links):
        if len(links[node]) == 1 and any(frozenset((node, n)) not in used for n in links[node]):
            lines.append(walk(node))
    for node in sorted(links):
        if any(frozenset((node, n)) not in used for n in links[node]):
            lines.append(walk(node))
    return lines


def _axis_of(a: Node, b: Node) -> int:
    return 0 if a[1] == b[1] else 1


def _at(mesh: Mesh, crossing: tuple[Node, Node], root: float) -> tuple[float, float]:
    """Plane coordinates of a crossing whose varying coordinate is ``root``."""
    a, b = crossing
    axis = _axis_of(a, b)
    x, y = mesh.coordinates(a)
    return (root, y) if axis == 0 else (x, root)


def _linear(mesh: Mesh, a: Node, b: Node) -> float:
    """The linear interpolate of ν = 0 between two samples (along their axis)."""
    axis = _axis_of(a, b)
    ua, ub = mesh.coordinates(a)[axis], mesh.coordinates(b)[axis]
    va, vb = mesh.nu[a], mesh.nu[b]
    return ua + (ub - ua) * va / (va - vb) if va != vb else 0.5 * (ua + ub)


def _edge(mesh: Mesh, a: Node, b: Node, grid_tol: float) -> _Edge:
    axis = _axis_of(a, b) if len(mesh.axes) == 2 else 0

    def trusted(v: float) -> float:
        # A sample may stand in for an end of the bracket only where its sign is
        # beyond doubt at the grid's tolerance; nearer zero the end is recomputed.
        return float(v) if abs(v) > 100.0 * grid_tol else math.nan

    return _Edge(
        mesh.point(a), mesh.axes[axis].key, mesh.coordinates(a)[axis],
        mesh.coordinates(b)[axis], trusted(mesh.nu[a]), trusted(mesh.nu[b]),
        derive=mesh.derive,
    )  # fmt: skip


#: Iterations of the edge root-finder before an edge is given up.
_MAX_ROUNDS = 60


def _scalar_evaluator(max_real: Callable[..., float]) -> Callable[..., list[float | None]]:
    """Wrap a one-point ``max_real`` (which raises on failure) as a batch evaluator."""

    def evaluate(points: list[dict[str, Any]], *args: Any) -> list[float | None]:
        out: list[float | None] = []
        for point in points:
            try:
                out.append(float(max_real(point, *args)))
            except (*_NUMERICAL_FAILURES, RuntimeError):
                out.append(None)
        return out

    return evaluate


def _evaluate_all(
    points: list[dict[str, Any]],
    args: tuple,
    workers: int,
    evaluate: Callable[..., list[float | None]] | None,
    backend: str = "loky",
) -> list[float]:
    """ν at every point (NaN where it cannot be had), batched over the workers."""
    if not points:
        return []
    if evaluate is not None:
        return [math.nan if v is None else v for v in evaluate(points, *args)]
    values: dict[int, float] = {}
    items = list(enumerate(points))
    for batch in stream(
        max_real_exponents_items, items, args, workers=workers, vectorized=True,
        backend=backend, dead=_dead_value,
    ):  # fmt: skip
        for index, value in batch:
            values[index] = math.nan if value is None else value
    return [values[i] for i in range(len(points))]


def _dead_value(item: tuple[int, dict[str, Any]], reason: str) -> tuple[int, None]:
    """A refinement point whose worker died under it: no value (the edge is dropped)."""
    return item[0], None


def _refine_edges(
    edges: list[_Edge],
    args: tuple,
    workers: int,
    evaluate: Callable[..., list[float | None]] | None,
    backend: str = "loky",
) -> list[tuple[float, float] | None]:
    """Roots of ν along every edge by the Illinois method, all edges per round.

    Each round evaluates the model once per unfinished edge, in one batched call, so
    the rounds (about six) and not the edges set the number of calls. The Illinois
    variant of regula falsi keeps a bracket (so it cannot leave the edge) and
    converges superlinearly; an edge stops when ``|ν| <= 1e-10`` or its bracket is
    below 1e-13, and it counts as refined only when ``|ν| <= RESIDUAL_LIMIT`` there.
    """
    n = len(edges)
    a = np.array([e.lo for e in edges], dtype=float)
    b = np.array([e.hi for e in edges], dtype=float)
    fa = np.array([e.zlo for e in edges], dtype=float)
    fb = np.array([e.zhi for e in edges], dtype=float)

    def at(i: int, v: float) -> dict[str, Any]:
        point = {**edges[i].base, edges[i].axis: float(v)}
        return point if edges[i].derive is None else edges[i].derive(point)

    # Ends whose grid sign is not beyond doubt are recomputed at the refinement tol.
    need = [
        (i, end)
        for i in range(n)
        for end in ("a", "b")
        if math.isnan((fa if end == "a" else fb)[i])
    ]
    values = _evaluate_all(
        [at(i, a[i] if end == "a" else b[i]) for i, end in need],
        args,
        workers,
        evaluate,
        backend,
    )
    for (i, end), v in zip(need, values, strict=True):
        (fa if end == "a" else fb)[i] = v
    result: list[tuple[float, float] | None] = [None] * n
    active = np.isfinite(fa) & np.isfinite(fb) & (fa * fb <= 0)
    for i in np.flatnonzero(active):
        for x, fx in ((a[i], fa[i]), (b[i], fb[i])):
            if abs(fx) <= _STOP_RESIDUAL:
                result[i] = (float(x), float(fx))
                active[i] = False
                break
    for _ in range(_MAX_ROUNDS):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        c = (a[idx] * fb[idx] - b[idx] * fa[idx]) / (fb[idx] - fa[idx])
        lo, hi = np.minimum(a[idx], b[idx]), np.maximum(a[idx], b[idx])
        outside = ~np.isfinite(c) | (c <= lo) | (c >= hi)
        c[outside] = 0.5 * (a[idx][outside] + b[idx][outside])
        fc = np.array(
            _evaluate_all(
                [at(i, x) for i, x in zip(idx, c, strict=True)], args, workers, evaluate, backend
            )
        )
        for k, i in enumerate(idx):
            if not math.isfinite(fc[k]):
                active[i] = False
                continue
            if abs(fc[k]) <= _STOP_RESIDUAL:
                result[i] = (float(c[k]), float(fc[k]))
                active[i] = False
                continue
            if fc[k] * fb[i] < 0:
                a[i], fa[i] = b[i], fb[i]
            else:
                fa[i] *= 0.5  # Illinois: halve the stale end so the next step moves it
            b[i], fb[i] = c[k], fc[k]
            if abs(b[i] - a[i]) <= _XTOL * max(1.0, abs(b[i])):
                if abs(fb[i]) <= RESIDUAL_LIMIT:
                    result[i] = (float(b[i]), float(fb[i]))
                active[i] = False
    return [r if r is not None and abs(r[1]) <= RESIDUAL_LIMIT else None for r in result]
