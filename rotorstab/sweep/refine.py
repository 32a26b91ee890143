"""Adaptive refinement: the narrow (lock-in) bands and crossings a grid steps over.

A grid samples the largest real exponent ν at its nodes only. A parametric (lock-in)
band — where a mode's frequency passes a multiple of ½ per rev, its multiplier pair
meets on the real axis at +1 or −1, splits, and one multiplier may leave the unit
circle — can be far narrower than the grid step (Wu & Sinha's rotor at μ = 0.4 has one
about 0.005 wide in ω_ζ near 0.48, on a grid of step 0.04). Between two nodes such a
band leaves no trace in ν, but it does in the frequencies: near a crossing of k/2 the
principal-branch frequency of a lightly damped mode folds back, so its distance to the
nearest multiple of ½ (:func:`lockin_distance`) is small at both nodes.

The samples of one *mesh* (a 2-D plane of two continuous swept keys, or a 1-D line of
one) sit on a dyadic lattice over the grid: a cell (a rectangle between lattice
points; an interval in 1-D) is split in halves along an axis when one of its sides
along that axis is *flagged*, level by level, each level one batched evaluation of the
new points. A side between two samples a, b of length h along an axis is flagged when

1. **lock-in is possible**: both have a lightly damped mode (real part above
   −:data:`NEAR_CIRCLE`) and ``d_a + d_b <= SLOPE_FACTOR * S * h``, where d is the
   distance of the folded frequency to {0, ½} and S the typical slope of d along the
   axis on the mesh's grid (its 90th percentile): a frequency that reaches a multiple
   of ½ and folds back between them must travel ``d_a + d_b`` (sides with both ends
   already inside one lock-in region, d = 0 at both, are not flagged); or
2. **ν could cross 0 unseen**: both stable, and ``max(ν_a, ν_b) + C h²/8 >= 0`` with C
   the typical curvature of ν along the axis (90th percentile of the grid's second
   differences): the largest excess of a parabola of that curvature over its chord; or
3. the cell is **ambiguous**: a saddle (the verdicts alternate around its corners), or
   more than two crossings around its boundary (a band entering at one side and
   leaving at another between stable corners): split across the sides holding them.

A cell is split along an axis only while its width there is above ``resolution``
times the axis range (default :data:`DEFAULT_RESOLUTION`); a flagged cell at that limit
is counted in :attr:`MeshStats.limited`. Constant-coefficient points (hover, μ = 0) have
no lock-in: their multipliers pass ±1 without meeting, and the rotor adapter gives them
no frequency distance. Combination resonances between two different modes are not
detected by rule 1 (only by rule 2).

A verdict change alone does not split a cell: the boundary tracer puts the crossing on
the true ν = 0 by root finding along the side (:mod:`rotorstab.sweep.boundary`).

The algorithm is deterministic: the same values give the same requests in the same
order, so a resumed run asks for the same points and finds them in its journal.
"""

from __future__ import annotations

import bisect
import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rotorstab.sweep.leaves import Leaves

__all__ = [
    "DEFAULT_RESOLUTION",
    "NEAR_CIRCLE",
    "SLOPE_FACTOR",
    "Axis",
    "Mesh",
    "MeshStats",
    "lockin_distance",
    "refine_meshes",
]

#: Finest cell, relative to each axis range, unless ``output.resolution`` says otherwise.
DEFAULT_RESOLUTION = 1e-3
#: Modes with a real exponent above −NEAR_CIRCLE (per rev) are watched for lock-in:
#: a parametric band's split must exceed the mode's damping, so heavily damped modes
#: (the flap mode of a rotor, ν ≈ −γ/16) cannot go unstable there.
NEAR_CIRCLE = 0.1
#: Safety factor on the typical slope of the frequency distance (rule 1).
SLOPE_FACTOR = 2.0
#: Quantile of the grid's slopes and curvatures taken as typical.
_QUANTILE = 0.9
#: Deepest dyadic level per axis (2^30 sub-cells: far below double precision's reach).
_MAX_LEVELS = 30


def lockin_distance(exponents: Sequence[Sequence[float | None]], fundamental: float = 1.0) -> float:
    """Distance of the lightly damped modes' folded frequencies to the nearest k/2.

    Parameters
    ----------
    exponents : sequence of [real, imag, ...]
        Characteristic exponents (per rev, principal branch ``imag`` in
        (−fundamental/2, fundamental/2]).
    fundamental : float
        The system's fundamental frequency (per rev) on which ``imag`` is folded.

    Returns
    -------
    float
        ``min |f − k/2|`` over the exponents with ``real > -NEAR_CIRCLE``, with
        ``f = |imag| / fundamental`` in [0, ½]; 0 for a point inside a lock-in region
        (a real multiplier pair: ``imag`` exactly 0 or ½); NaN when no mode is lightly
        damped.
    """
    best = math.nan
    for exponent in exponents:
        real, imag = exponent[0], exponent[1]
        if real is None or imag is None or not real > -NEAR_CIRCLE:
            continue
        f = abs(float(imag)) / fundamental
        d = max(0.0, min(f, 0.5 - f))
        best = d if math.isnan(best) else min(best, d)
    return best


@dataclass
class Axis:
    """One refinable axis: its grid values and the dyadic lattice over them.

    Lattice coordinate ``I = i * 2**levels + k`` is grid value ``i`` plus ``k / 2**levels``
    of the step to the next one.
    """

    key: str
    values: NDArray[np.float64]  # sorted grid values
    levels: int

    @classmethod
    def over(cls, key: str, values: Sequence[float], resolution: float) -> Axis:
        """The axis over grid values, deep enough for cells of ``resolution`` × range."""
        values = np.sort(np.asarray(values, dtype=float))
        span = float(values[-1] - values[0]) if values.size > 1 else 0.0
        steps = np.diff(values)
        if span <= 0 or not steps.size:
            return cls(key, values, 0)
        levels = math.ceil(math.log2(max(1.0, float(steps.max()) / (resolution * span))))
        return cls(key, values, min(levels, _MAX_LEVELS))

    @property
    def scale(self) -> int:
        """Lattice steps per grid step."""
        return 1 << self.levels

    @property
    def span(self) -> float:
        """The axis range."""
        return float(self.values[-1] - self.values[0]) if self.values.size > 1 else 0.0

    def value(self, coordinate: int) -> float:
        """The parameter value at a lattice coordinate."""
        # Memoized: refinement asks for the same few thousand coordinates ~10⁵ times.
        memo = self.__dict__.setdefault("_memo", {})
        value = memo.get(coordinate)
        if value is None:
            i, k = divmod(int(coordinate), self.scale)
            v = self.values
            value = float(v[i] if k == 0 else v[i] + (k / self.scale) * (v[i + 1] - v[i]))
            memo[coordinate] = value
        return value


Cell = tuple[int, int, int, int]  # (I0, I1, J0, J1); J0 == J1 == 0 on a 1-D mesh
Node = tuple[int, int]


@dataclass
class MeshStats:
    """What refinement did on one mesh."""

    added: int = 0  # refined points requested (new or read back)
    levels: int = 0  # refinement levels run
    limited: int = 0  # flagged cells left at the resolution limit
    budget: bool = False  # stopped by the point budget
    finest: list[float] = field(default_factory=list)  # finest cell width per axis


class Mesh:
    """The samples of one plane (``x``, ``y``) or line (``x``) of a sweep.

    Parameters
    ----------
    axes : list of Axis
        ``[x]`` or ``[x, y]``.
    fixed : dict
        The values of the other swept keys on this mesh.
    nu, dist : ndarray, shape (ny, nx) or (nx,)
        ν (NaN where failed) and :func:`lockin_distance` (NaN: none) at the grid nodes,
        indexed by the positions of the sorted axis values.
    base : dict
        The other keys of every point (turned into a point by :meth:`point`).
    """

    def __init__(
        self,
        axes: list[Axis],
        fixed: dict[str, Any],
        nu: NDArray,
        dist: NDArray,
        base: dict[str, Any] | None = None,
        derive: Callable[[dict[str, Any]], dict[str, Any]] | None = None,
    ) -> None:
        self.axes = axes
        #: Completes a point (a blade case's p, omega_zeta from its rpm), or None.
        self.derive = derive
        self.fixed = dict(fixed)
        self.base = dict(base or {})
        nu = np.asarray(nu, dtype=float).reshape(-1 if len(axes) == 1 else nu.shape)
        dist = np.asarray(dist, dtype=float).reshape(nu.shape)
        if len(axes) == 1:
            nu, dist = nu[None, :], dist[None, :]
        self.nu: dict[Node, float] = {}
        self.dist: dict[Node, float] = {}
        self.refined: set[Node] = set()
        sx = axes[0].scale
        sy = axes[1].scale if len(axes) == 2 else 1
        ny, nx = nu.shape
        self.rows: dict[int, list[int]] = {}
        self.cols: dict[int, list[int]] = {}
        xs = [i * sx for i in range(nx)]
        ys = [j * sy for j in range(ny)] if len(axes) == 2 else [0]
        nodes = [(x, y) for y in ys for x in xs]
        self.nu.update(zip(nodes, nu.ravel().tolist(), strict=True))
        self.dist.update(zip(nodes, dist.ravel().tolist(), strict=True))
        self.rows = {y: list(xs) for y in ys}
        self.cols = {x: list(ys) for x in xs}
        # The cells share the nodes' int objects (made anew, they took 112 bytes a cell);
        # cy has one more row for a plane of a single row.
        cy = [*ys, len(ys) * sy]
        self.cells: list[Cell] = [
            (xs[i], xs[i + 1], *((cy[j], cy[j + 1]) if len(axes) == 2 else (0, 0)))
            for j in range(max(ny - 1, 1) if len(axes) == 2 else 1)
            for i in range(nx - 1)
        ]
        self._coarse_nu, self._coarse_dist = nu, dist
        self._slope = [self._typical(a, "slope") for a in range(len(axes))]
        self.stats = MeshStats(finest=[_step(ax) for ax in axes])

    # ------------------------------------------------------------------ samples

    def _add(self, node: Node, nu: float, dist: float) -> None:
        self.nu[node] = nu
        self.dist[node] = dist
        bisect.insort(self.rows.setdefault(node[1], []), node[0])
        bisect.insort(self.cols.setdefault(node[0], []), node[1])

    def coordinates(self, node: Node) -> tuple[float, ...]:
        """The axis values of a lattice node."""
        return tuple(ax.value(c) for ax, c in zip(self.axes, node, strict=False))

    def point(self, node: Node) -> dict[str, Any]:
        """The full parameter dict of a node (``base`` with the axis values)."""
        point = {
            **self.base,
            **dict(zip((a.key for a in self.axes), self.coordinates(node), strict=True)),
        }
        return point if self.derive is None else self.derive(point)

    def side(self, axis: int, fixed: int, lo: int, hi: int) -> list[Node]:
        """The samples on a cell side, in order: along ``axis`` at coordinate ``fixed``."""
        line = self.rows.get(fixed, []) if axis == 0 else self.cols.get(fixed, [])
        a, b = bisect.bisect_left(line, lo), bisect.bisect_right(line, hi)
        return [(c, fixed) if axis == 0 else (fixed, c) for c in line[a:b]]

    def boundary(self, cell: Cell) -> list[Node]:
        """The samples around a cell, counter-clockwise from (I0, J0), each once."""
        i0, i1, j0, j1 = cell
        if len(self.axes) == 1:
            return self.side(0, 0, i0, i1)
        bottom = self.side(0, j0, i0, i1)
        right = self.side(1, i1, j0, j1)
        top = self.side(0, j1, i0, i1)[::-1]
        left = self.side(1, i0, j0, j1)[::-1]
        return bottom[:-1] + right[:-1] + top[:-1] + left[:-1]

    # ------------------------------------------------------------------ criteria

    def _typical(self, axis: int, what: str) -> float:
        """90th percentile of the grid's |slope| of the distance, or |curvature| of ν."""
        values = self.axes[axis].values
        if values.size < 3 - (what == "slope"):
            return 0.0
        z = self._coarse_dist if what == "slope" else self._coarse_nu
        z = z.T if axis == 1 else z  # differences along the last axis
        h = np.diff(values)
        with np.errstate(invalid="ignore"):
            d1 = np.diff(z, axis=1) / h
            s = (
                np.abs(d1)
                if what == "slope"
                else np.abs(2.0 * np.diff(d1, axis=1) / (h[1:] + h[:-1]))
            )
        s = s[np.isfinite(s)]
        return float(np.quantile(s, _QUANTILE)) if s.size else 0.0

    def flagged(self, a: Node, b: Node, axis: int) -> bool:
        """Whether the side from sample a to sample b (along ``axis``) needs refining."""
        nu_a, nu_b = self.nu[a], self.nu[b]
        if not (math.isfinite(nu_a) and math.isfinite(nu_b)):
            return False
        h = abs(self.axes[axis].value(b[axis]) - self.axes[axis].value(a[axis]))
        d_a, d_b = self.dist[a], self.dist[b]
        if (
            math.isfinite(d_a)
            and math.isfinite(d_b)
            and d_a > 0
            and d_b > 0
            and d_a + d_b <= SLOPE_FACTOR * self._slope[axis] * h
            and self._folds(a, b, axis)
        ):
            return True
        top = max(nu_a, nu_b)
        return top < 0 and top + self._local_curvature(a, b, axis) * h * h / 8.0 >= 0

    def _line(self, a: Node, axis: int) -> tuple[list[int], int]:
        line = self.rows[a[1]] if axis == 0 else self.cols[a[0]]
        return line, bisect.bisect_left(line, a[axis])

    def _folds(self, a: Node, b: Node, axis: int) -> bool:
        """Whether the frequency distance may have a minimum (a fold) within [a, b].

        A frequency that reaches a multiple of ½ and turns back leaves a V in the
        distance: it falls towards the side and rises after it (or has its lowest
        sample at one end). A distance that keeps falling or rising through the
        side's neighbours on its line folds elsewhere.
        """
        line, ia = self._line(a, axis)

        def dist(i: int) -> float:
            if not 0 <= i < len(line):
                return math.inf  # beyond the line's end: no sample says otherwise
            c = line[i]
            value = self.dist[(c, a[1]) if axis == 0 else (a[0], c)]
            return value if math.isfinite(value) else math.inf

        before, d_a, d_b, after = dist(ia - 1), dist(ia), dist(ia + 1), dist(ia + 2)
        return before >= d_a and after >= d_b

    def _local_curvature(self, a: Node, b: Node, axis: int) -> float:
        """|ν''| near a side: the larger second divided difference at its two ends.

        From the neighbouring samples on the same line (a flat ν, such as an undamped
        system's, has none; a smooth one little, and less as the cells shrink).
        """
        line, ia = self._line(a, axis)
        ax = self.axes[axis]

        def node(c: int) -> Node:
            return (c, a[1]) if axis == 0 else (a[0], c)

        out = 0.0
        for i0 in (ia - 1, ia):
            if i0 < 0 or i0 + 2 >= len(line):
                continue
            c = [line[i0], line[i0 + 1], line[i0 + 2]]
            u = [ax.value(x) for x in c]
            v = [self.nu[node(x)] for x in c]
            if not all(math.isfinite(t) and t < 0 for t in v):
                continue  # a kink at a verdict change is no curvature
            d1 = (v[1] - v[0]) / (u[1] - u[0])
            d2 = (v[2] - v[1]) / (u[2] - u[1])
            out = max(out, abs(2.0 * (d2 - d1) / (u[2] - u[0])))
        return out

    def candidates(self) -> list[Cell]:
        """The grid cells with a side that may be flagged, or a saddle (vectorized)."""
        nu, dist = self._coarse_nu, self._coarse_dist
        x = self.axes[0].values
        along_x = _side_flags(nu, dist, x, self._slope[0])  # (ny, nx - 1)
        if len(self.axes) == 1:
            return [c for c, f in zip(self.cells, along_x[0], strict=True) if f]
        y = self.axes[1].values
        along_y = _side_flags(nu.T, dist.T, y, self._slope[1]).T  # (ny - 1, nx)
        cell_x = along_x[:-1, :] | along_x[1:, :]
        cell_y = along_y[:, :-1] | along_y[:, 1:]
        s = nu >= 0
        c00, c10, c11, c01 = s[:-1, :-1], s[:-1, 1:], s[1:, 1:], s[1:, :-1]
        saddle = (c00 == c11) & (c10 == c01) & (c00 != c10)
        flagged = (cell_x | cell_y | saddle).ravel()  # cells are in row order (j, i)
        return [c for c, f in zip(self.cells, flagged.tolist(), strict=True) if f]

    def splits(self, cell: Cell) -> tuple[bool, bool]:
        """Whether to split a cell along x and along y (before the resolution limit)."""
        i0, i1, j0, j1 = cell
        along = [False, False]
        sides = [(0, j0, i0, i1)] + ([(0, j1, i0, i1), (1, i0, j0, j1), (1, i1, j0, j1)]
                                     if len(self.axes) == 2 else [])  # fmt: skip
        for axis, fixed, lo, hi in sides:
            if along[axis]:
                continue
            nodes = self.side(axis, fixed, lo, hi)
            along[axis] = any(self.flagged(p, q, axis) for p, q in itertools.pairwise(nodes))
        if len(self.axes) == 2 and not all(along):
            signs = [self.nu[n] >= 0 for n in ((i0, j0), (i1, j0), (i1, j1), (i0, j1))]
            if signs[0] == signs[2] and signs[1] == signs[3] and signs[0] != signs[1]:
                along = [True, True]  # a saddle
        if len(self.axes) == 2 and not all(along):
            # More than two crossings around the cell (e.g. a band entering at the
            # bottom and leaving at the top between stable corners): how they join
            # inside is unknown; split across the sides that hold them.
            crossed = [False, False]
            count = 0
            for axis, fixed, lo, hi in sides:
                nodes = self.side(axis, fixed, lo, hi)
                changes = sum(
                    (self.nu[p] >= 0) != (self.nu[q] >= 0) for p, q in itertools.pairwise(nodes)
                )
                count += changes
                crossed[axis] |= changes > 0
            if count > 2:
                along = [along[0] or crossed[0], along[1] or crossed[1]]
        return along[0], along[1]


def _side_flags(nu: NDArray, dist: NDArray, u: NDArray, slope: float) -> NDArray:
    """Rules 1 and 2 on every grid side along the last axis (a superset, for speed).

    Thresholds are loosened by 1e-9 relative, so that no side the exact test
    (:meth:`Mesh.flagged`) would flag is missed; that test then decides.
    """
    loose = 1.0 + 1e-9
    h = np.diff(u)
    d_a, d_b = dist[:, :-1], dist[:, 1:]
    inf = np.full((dist.shape[0], 1), np.inf)
    cleaned = np.where(np.isfinite(dist), dist, np.inf)
    before = np.hstack([inf, cleaned[:, :-2]]) if dist.shape[1] > 1 else inf
    after = np.hstack([cleaned[:, 2:], inf])
    with np.errstate(invalid="ignore"):
        lockin = (
            np.isfinite(d_a) & np.isfinite(d_b) & (d_a > 0) & (d_b > 0)
            & (d_a + d_b <= loose * SLOPE_FACTOR * slope * h)
            & (before >= d_a) & (after >= d_b)
        )  # fmt: skip
        curvature = np.zeros_like(d_a)
        if u.size >= 3:
            d1 = np.diff(nu, axis=1) / h
            c = np.abs(2.0 * np.diff(d1, axis=1) / (h[1:] + h[:-1]))
            stable = (nu < 0) & np.isfinite(nu)
            ok = stable[:, :-2] & stable[:, 1:-1] & stable[:, 2:]
            c = np.where(ok & np.isfinite(c), c, 0.0)
            curvature[:, :-1] = np.maximum(curvature[:, :-1], c)  # triple starting at a
            curvature[:, 1:] = np.maximum(curvature[:, 1:], c)  # triple ending at b
        top = np.maximum(nu[:, :-1], nu[:, 1:])
        margin = (top < 0) & (top + loose * curvature * h * h / 8.0 >= -1e-300)
        finite = np.isfinite(nu[:, :-1]) & np.isfinite(nu[:, 1:])
    return finite & (lockin | margin)


def _step(axis: Axis) -> float:
    return float(np.diff(axis.values).min()) if axis.values.size > 1 else 0.0


Evaluator = Callable[[list[tuple["Mesh", Node]]], list[tuple[float, float]]]


def refine_meshes(
    meshes: Sequence[Mesh],
    evaluate: Evaluator,
    *,
    resolution: float = DEFAULT_RESOLUTION,
    budget: int | None = None,
) -> int:
    """Refine every mesh in place, all meshes advancing level by level together.

    Parameters
    ----------
    meshes : sequence of Mesh
    evaluate : callable
        ``evaluate([(mesh, node), ...]) -> [(nu, dist), ...]``: the model at the new
        nodes (``mesh.point(node)``), NaN for a failed point; one call per level.
    resolution : float
        Finest cell width relative to each axis range.
    budget : int, optional
        Most refined points in all; refinement stops (``MeshStats.budget``) beyond.

    Returns
    -------
    int
        Refined points requested in all.
    """
    # Level 0 on the grid's arrays: only cells with a flagged side are looked at again.
    active = {(id(m), c): (m, c) for m in meshes for c in m.candidates()}
    leaves = {
        id(m): Leaves(m.cells, m.axes[0].scale, _scale_y(m), len(m.axes) == 2) for m in meshes
    }
    total = 0
    while active:
        splits: list[tuple[Mesh, Cell, bool, bool]] = []
        for mesh, cell in active.values():
            along = mesh.splits(cell)
            two = len(mesh.axes) == 2
            can = [_can_split(mesh, cell, a, resolution) for a in range(len(mesh.axes))]
            sx, sy = along[0] and can[0], two and along[1] and can[1]
            if (along[0] and not can[0]) or (two and along[1] and not can[1]):
                mesh.stats.limited += 1
            if sx or sy:
                splits.append((mesh, cell, sx, sy))
        if not splits:
            break
        requests: list[tuple[Mesh, Node]] = []
        seen: set[tuple[int, Node]] = set()
        children: dict[tuple[int, Cell], tuple[Mesh, Cell]] = {}
        for mesh, cell, sx, sy in splits:
            new_cells, nodes = _split(cell, sx, sy)
            leaves[id(mesh)].replace(cell, new_cells)
            children.update({(id(mesh), c): (mesh, c) for c in new_cells})
            for node in nodes:
                if node not in mesh.nu and (id(mesh), node) not in seen:
                    seen.add((id(mesh), node))
                    requests.append((mesh, node))
        if budget is not None and total + len(requests) > budget:
            for mesh in meshes:
                mesh.stats.budget = True
            for mesh, cell, _, _ in splits:  # undo this level's splits: no samples for them
                leaves[id(mesh)].undo(cell)
            break
        values = evaluate(requests) if requests else []
        touched: dict[int, list[Node]] = {}
        for (mesh, node), (nu, dist) in zip(requests, values, strict=True):
            mesh._add(node, float(nu), float(dist))
            mesh.refined.add(node)
            mesh.stats.added += 1
            touched.setdefault(id(mesh), []).append(node)
        total += len(requests)
        for mesh in meshes:
            if id(mesh) in touched:
                mesh.stats.levels += 1
        # Next level: the new cells, and the leaves that gained a sample on a side.
        active = children
        for mesh in meshes:
            for node in touched.get(id(mesh), []):
                for cell in leaves[id(mesh)].around(node):
                    active.setdefault((id(mesh), cell), (mesh, cell))
    for mesh in meshes:
        mesh.cells = leaves[id(mesh)].all()
        if mesh.cells:
            mesh.stats.finest = [
                min(_width(mesh, c, a) for c in mesh.cells) for a in range(len(mesh.axes))
            ]
    return total


def _scale_y(mesh: Mesh) -> int:
    return mesh.axes[1].scale if len(mesh.axes) == 2 else 1


def _width(mesh: Mesh, cell: Cell, axis: int) -> float:
    lo, hi = (cell[0], cell[1]) if axis == 0 else (cell[2], cell[3])
    ax = mesh.axes[axis]
    return abs(ax.value(hi) - ax.value(lo))


def _can_split(mesh: Mesh, cell: Cell, axis: int, resolution: float) -> bool:
    lo, hi = (cell[0], cell[1]) if axis == 0 else (cell[2], cell[3])
    if hi - lo < 2:
        return False
    return _width(mesh, cell, axis) > resolution * mesh.axes[axis].span


def _split(cell: Cell, sx: bool, sy: bool) -> tuple[list[Cell], list[Node]]:
    i0, i1, j0, j1 = cell
    xs = [i0, (i0 + i1) // 2, i1] if sx else [i0, i1]
    ys = [j0, (j0 + j1) // 2, j1] if sy else [j0, j1]
    cells = [
        (xs[a], xs[a + 1], ys[b], ys[b + 1]) for b in range(len(ys) - 1) for a in range(len(xs) - 1)
    ]
    nodes = [(x, y) for y in dict.fromkeys(ys) for x in xs]
    return cells, nodes
