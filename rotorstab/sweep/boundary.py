"""Stability boundaries in the p–ω_ζ plane: contoured on the grid, refined on the model.

For every *plane* — one combination of the swept parameters other than p and ω_ζ —
the grid of the largest real exponent ν(p, ω_ζ) is contoured at ν = 0 with contourpy.
Each contour vertex lies on a grid edge between two nodes of opposite sign (contourpy
interpolates along edges; ``corner_mask=False`` keeps it off quad diagonals). That
edge brackets a root of the model's ν along one coordinate, and each vertex is moved
onto it by a bracketing root-finder (Illinois) that advances all edges together, so
that each round is one batched evaluation of the model, at a tolerance of at most
:data:`REFINE_TOL`, until ``|ν| <= RESIDUAL_LIMIT``.

Vertices that cannot be refined (the bracket does not hold at the refinement
tolerance, an evaluation fails, or ``|ν|`` stays above the limit) are **dropped**:
every reported point is a refined one. Failed grid points are masked, so the contour
never crosses their edges.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import contourpy
import numpy as np
from numpy.typing import NDArray

from rotorstab.sweep.batch import max_real_exponents_items
from rotorstab.sweep.case import Case
from rotorstab.sweep.lazygrid import Grid
from rotorstab.sweep.point import _NUMERICAL_FAILURES, MODEL_KEYS, max_real_exponent_at
from rotorstab.sweep.workers import stream

__all__ = [
    "PLANE_AXES",
    "REFINE_TOL",
    "RESIDUAL_LIMIT",
    "BoundaryCurve",
    "find_boundaries",
    "plane_axes",
]

#: The plane in which boundaries are drawn.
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
        Values of the swept parameters other than p and ω_ζ on this plane.
    p, omega_zeta : ndarray, shape (m,)
        Points along the curve, in order (a closed curve repeats its first point).
    residual : ndarray, shape (m,)
        Max real exponent recomputed at each refined point (|.| <= 1e-8).
    """

    curve: int
    fixed: dict[str, Any]
    p: NDArray[np.float64]
    omega_zeta: NDArray[np.float64]
    residual: NDArray[np.float64]


@dataclass
class _Edge:
    """A grid edge crossed by the contour: the varying axis, its ends and values."""

    base: dict[str, Any]  # the full point at the low end
    axis: str  # "p" or "omega_zeta": the coordinate that varies along the edge
    lo: float
    hi: float
    zlo: float  # grid value at lo, NaN where its sign is not beyond doubt
    zhi: float
    result: tuple[float, float] | None = field(default=None)  # (root, residual)


def plane_axes(case: Case) -> tuple[str, str] | None:
    """``("p", "omega_zeta")`` when both are swept (≥ 2 values each), else None."""
    swept = case.swept()
    return PLANE_AXES if all(a in swept for a in PLANE_AXES) else None


def find_boundaries(
    case: Case,
    points: Sequence[dict[str, Any]] | NDArray[np.float64],
    *,
    workers: int = 1,
    max_real: Callable[..., float] = max_real_exponent_at,
    backend: str = "loky",
) -> tuple[list[BoundaryCurve], dict[str, int]]:
    """Refined stability boundaries of a finished sweep.

    Parameters
    ----------
    case : Case
        The sweep (its method and options are used for refinement, its tol capped at
        :data:`REFINE_TOL`).
    points : sequence of dict, or ndarray
        Rows in grid order (as in :attr:`SweepResult.points`), or just the largest
        real exponent of each grid point in grid order, NaN where the point failed
        (what :func:`~rotorstab.sweep.runner.run_sweep` passes: no rows in memory).
    workers : int
        Worker processes for the refinement (1: in this process).
    backend : str
        ``"loky"`` or ``"dask"`` (see :func:`~rotorstab.sweep.workers.stream`).
    max_real : callable
        ``max_real(point, method, tol, options, full_mbc) -> float``, raising on
        failure; a module-level function (it is sent to the workers).

    Returns
    -------
    curves : list of BoundaryCurve
        Empty when p and ω_ζ are not both swept.
    stats : dict
        ``{"vertices": .., "edges": .., "refined": .., "dropped": ..}``.
    """
    stats = {"vertices": 0, "edges": 0, "refined": 0, "dropped": 0}
    if plane_axes(case) is None:
        return [], stats
    grid = Grid(case)
    if isinstance(points, np.ndarray):
        values = np.asarray(points, dtype=float)
    else:
        values = np.array([_value(row) for row in points], dtype=float)
    if values.shape != (len(grid),):
        raise ValueError(f"{values.size} values for a grid of {len(grid)} points")
    nu = values.reshape(grid.shape)
    p_order = np.argsort(np.asarray(case.parameters["p"], dtype=float), kind="stable")
    oz_order = np.argsort(np.asarray(case.parameters["omega_zeta"], dtype=float), kind="stable")
    p_values = np.asarray(case.parameters["p"], dtype=float)[p_order]
    oz_values = np.asarray(case.parameters["omega_zeta"], dtype=float)[oz_order]
    others = [k for k in case.swept() if k not in PLANE_AXES]

    # 1. Contour every plane; collect the edges its vertices lie on.
    planes = []
    edges: dict[tuple, _Edge] = {}
    for combo_at in itertools.product(*(range(len(case.parameters[k])) for k in others)):
        combo = tuple(case.parameters[k][j] for k, j in zip(others, combo_at, strict=True))
        fixed = dict(zip(others, combo, strict=True))
        at = dict(zip(others, combo_at, strict=True))
        # z[i, j] = ν at (p_values[i], oz_values[j]) on this plane.
        index = tuple(
            p_order[:, None] if k == "p" else oz_order[None, :] if k == "omega_zeta"
            else at.get(k, 0)
            for k in grid.keys
        )  # fmt: skip
        z = nu[index]
        base_at = functools.partial(_base_at, grid, p_order, oz_order, at)
        lines = _zero_lines(oz_values, p_values, z)
        plane_lines = []
        for line in lines:
            keys = []
            for oz, p in line:
                stats["vertices"] += 1
                key = _edge_of(oz, p, oz_values, p_values, z, base_at, case.tol)
                if key is None:
                    keys.append(None)
                    continue
                full_key = (combo, *key[:3])
                if full_key not in edges:
                    edges[full_key] = key[3]
                keys.append(full_key)
            plane_lines.append(keys)
        planes.append((fixed, plane_lines))

    # 2. Refine every distinct edge once, all edges advancing together.
    tol = min(case.tol, REFINE_TOL)
    order = list(edges)
    args = (case.method, tol, dict(case.options), case.full_mbc)
    evaluate = _scalar_evaluator(max_real) if max_real is not max_real_exponent_at else None
    results = _refine_edges([edges[k] for k in order], args, workers, evaluate, backend)
    for key, result in zip(order, results, strict=True):
        edges[key].result = result
    stats["edges"] = len(edges)

    # 3. Assemble the curves from refined vertices only.
    curves: list[BoundaryCurve] = []
    for fixed, plane_lines in planes:
        for keys in plane_lines:
            ps, ozs, res = [], [], []
            for key in keys:
                edge = edges.get(key) if key is not None else None
                if edge is None or edge.result is None:
                    stats["dropped"] += 1
                    continue
                stats["refined"] += 1
                root, residual = edge.result
                p_here = root if edge.axis == "p" else edge.base["p"]
                oz_here = root if edge.axis == "omega_zeta" else edge.base["omega_zeta"]
                ps.append(p_here)
                ozs.append(oz_here)
                res.append(residual)
            if ps:
                curves.append(
                    BoundaryCurve(
                        curve=len(curves),
                        fixed=dict(fixed),
                        p=np.array(ps, dtype=float),
                        omega_zeta=np.array(ozs, dtype=float),
                        residual=np.array(res, dtype=float),
                    )
                )
    return curves, stats


def _base_at(
    grid: Grid, p_order: NDArray, oz_order: NDArray, at: dict[str, int], i: int, j: int
) -> dict[str, Any]:
    """The parameters of plane node (p_values[i], oz_values[j])."""
    positions = [
        p_order[i] if k == "p" else oz_order[j] if k == "omega_zeta" else at.get(k, 0)
        for k in grid.keys
    ]
    point = grid[grid.flat_index(positions)]
    return {k: point[k] for k in MODEL_KEYS}


def _value(row: dict[str, Any]) -> float:
    v = row.get("max_real_exponent")
    return math.nan if v is None or row.get("status") == "failed" else float(v)


def _zero_lines(x: NDArray, y: NDArray, z: NDArray) -> list[NDArray]:
    """The ν = 0 lines of z[y_i, x_j], failed (NaN) nodes masked."""
    zm = np.ma.masked_invalid(z)
    if zm.count() < 4:
        return []
    gen = contourpy.contour_generator(
        x=x, y=y, z=zm, name="serial", corner_mask=False, line_type="Separate"
    )
    return [np.asarray(line, dtype=float) for line in gen.lines(0.0) if len(line)]


def _edge_of(
    oz: float,
    p: float,
    oz_values: NDArray,
    p_values: NDArray,
    z: NDArray,
    base_at: Callable[[int, int], dict[str, Any]],
    grid_tol: float,
) -> tuple | None:
    """The grid edge a contour vertex lies on, if its ends bracket a sign change."""

    def at(values: NDArray, v: float) -> int | None:
        scale = max(1.0, float(np.max(np.abs(values))))
        i = int(np.argmin(np.abs(values - v)))
        return i if abs(values[i] - v) <= 1e-12 * scale else None

    i = at(p_values, p)
    j = at(oz_values, oz)
    if i is not None and (j is None or j + 1 < len(oz_values)):
        # Along a row: ω_ζ varies between oz_values[j] and oz_values[j + 1].
        j0 = min(int(np.searchsorted(oz_values, oz, side="right")) - 1, len(oz_values) - 2)
        if j0 < 0:
            return None
        a, b = (i, j0), (i, j0 + 1)
        axis, lo, hi = "omega_zeta", oz_values[j0], oz_values[j0 + 1]
    elif j is not None:
        i0 = min(int(np.searchsorted(p_values, p, side="right")) - 1, len(p_values) - 2)
        if i0 < 0:
            return None
        a, b = (i0, j), (i0 + 1, j)
        axis, lo, hi = "p", p_values[i0], p_values[i0 + 1]
    else:
        return None
    za, zb = z[a], z[b]
    if not (np.isfinite(za) and np.isfinite(zb)) or za * zb > 0 or za == zb:
        return None
    base = base_at(*a)

    def trusted(v: float) -> float:
        # The grid value may stand in for an end of the bracket only where its sign is
        # beyond doubt at the grid's tolerance; nearer zero the end is recomputed.
        return float(v) if abs(v) > 100.0 * grid_tol else math.nan

    return (axis, a, b, _Edge(base, axis, float(lo), float(hi), trusted(za), trusted(zb)))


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
        return {**edges[i].base, edges[i].axis: float(v)}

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
