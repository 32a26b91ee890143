"""The unstable regions of a boundary plane, kept as two numpy arrays per plane.

:func:`~rotorstab.sweep.boundary.trace` shades the unstable part of every leaf cell of a
plane: one small polygon per cell (or per run of unstable samples around it), a few
hundred thousand of them on a 10⁶-point map. Kept as one Python object per polygon
(a dict and two arrays, ~0.6 kB each) they were a third of the sweep's memory by the
time the PNG was drawn. :class:`PlaneRegions` keeps a plane's polygons as one
``(V, 2)`` array of vertices and one array of where each polygon starts (~16 bytes a
vertex, ~8 a polygon); the figure turns them into paths one plane at a time.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["PlaneRegions", "Region", "RegionsBuilder"]


@dataclass
class Region:
    """The unstable part of one leaf cell: a polygon in the plane's (x, y)."""

    fixed: dict[str, Any]
    x: NDArray[np.float64]
    y: NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class PlaneRegions:
    """The unstable polygons of one plane, in the order they were traced.

    Attributes
    ----------
    fixed : dict
        The values of the swept keys other than the plane's two on this plane.
    xy : ndarray, shape (V, 2), float64
        Every polygon's vertices (x, y in the plane's coordinates), polygon after polygon.
    starts : ndarray, shape (R + 1,), int64
        Polygon ``i`` is ``xy[starts[i]:starts[i + 1]]`` (not closed: the first vertex is
        not repeated).
    """

    fixed: dict[str, Any]
    xy: NDArray[np.float64]
    starts: NDArray[np.int64]

    def __len__(self) -> int:
        return self.starts.size - 1

    def polygon(self, i: int) -> NDArray[np.float64]:
        """Polygon ``i``, shape (n, 2) (a view into :attr:`xy`)."""
        return self.xy[self.starts[i] : self.starts[i + 1]]

    def polygons(self) -> Iterator[NDArray[np.float64]]:
        """Every polygon in order, each shape (n, 2) (views into :attr:`xy`)."""
        bounds = self.starts.tolist()
        for lo, hi in itertools.pairwise(bounds):
            yield self.xy[lo:hi]

    def regions(self) -> Iterator[Region]:
        """The polygons as :class:`Region` objects (copies, one per polygon)."""
        for xy in self.polygons():
            yield Region(dict(self.fixed), xy[:, 0].copy(), xy[:, 1].copy())


class RegionsBuilder:
    """Collects one plane's polygons vertex by vertex; :meth:`build` packs them.

    Parameters
    ----------
    fixed : dict
        The plane's other swept values (copied).
    """

    def __init__(self, fixed: dict[str, Any]) -> None:
        self.fixed = dict(fixed)
        self._coords: list[float] = []  # x0, y0, x1, y1, ... of every vertex
        self._starts: list[int] = [0]

    def add(self, xs: list[float], ys: list[float]) -> None:
        """One polygon, its vertices in order."""
        if len(xs) != len(ys):
            raise ValueError(f"{len(xs)} x values and {len(ys)} y values")
        for x, y in zip(xs, ys, strict=True):
            self._coords += (x, y)
        self._starts.append(self._starts[-1] + len(xs))

    def __len__(self) -> int:
        return len(self._starts) - 1

    def build(self) -> PlaneRegions | None:
        """The plane's :class:`PlaneRegions`, or None when it has no polygon."""
        if not len(self):
            return None
        xy = np.array(self._coords, dtype=np.float64).reshape(-1, 2)
        return PlaneRegions(self.fixed, xy, np.array(self._starts, dtype=np.int64))
