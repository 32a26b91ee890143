"""The unstable shading of a boundary map, drawn from the planes' compact polygon arrays.

A 10⁶-point map shades a few hundred thousand small polygons
(:class:`~rotorstab.sweep.regions.PlaneRegions`). A ``PolyCollection`` built from them
holds a matplotlib ``Path`` (an object and two arrays, ~0.6 kB) per polygon from the
moment it is made until the figure is saved, every plane's at once. The
:class:`CompactPolygons` collection keeps the planes' arrays and makes the paths only
when matplotlib asks for them (its data limits when it is added, and the drawing of
this collection), dropping them after: one series' paths at a time. The paths are
those ``PolyCollection`` makes (each polygon closed by repeating its first vertex), in
the same order, so the pixels are the same.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import PolyCollection
from matplotlib.path import Path

from rotorstab.sweep.regions import PlaneRegions

__all__ = ["CompactPolygons", "shade"]


class CompactPolygons(PolyCollection):
    """A ``PolyCollection`` of the polygons of some planes, its paths made on demand.

    Parameters
    ----------
    planes : sequence of PlaneRegions
        Drawn in order, each plane's polygons in order.
    **kwargs
        As for ``PolyCollection`` (facecolors, alpha, zorder ...).
    """

    def __init__(self, planes: Sequence[PlaneRegions], **kwargs: Any) -> None:
        super().__init__([], **kwargs)
        self._planes = list(planes)
        self._drawing: list[Path] | None = None

    def get_paths(self) -> list[Path]:
        """Every polygon as a closed path (made now; kept only while drawing)."""
        if self._drawing is not None:
            return self._drawing
        return _closed_paths(xy for plane in self._planes for xy in plane.polygons())

    def draw(self, renderer: Any) -> None:
        """Draw with one set of paths (matplotlib asks for them more than once)."""
        self._drawing = self.get_paths()
        try:
            super().draw(renderer)
        finally:
            self._drawing = None


def _closed_paths(polygons: Iterable[np.ndarray]) -> list[Path]:
    """``Path(closed xy, closed=True)`` of each polygon (``Path(xy)`` of an empty one).

    Made the way matplotlib makes its own paths in bulk (``Path._fast_from_codes_and_verts``,
    the attributes copied from one constructed path, the codes shared by polygons of
    a size): the constructor's checks cost 7 µs a path, a quarter of drawing a 10⁴-point
    map, whose polygons matplotlib asks for three times. The same vertices, codes and
    simplification settings: the same pixels (tests/test_regions.py).
    """
    fast = getattr(Path, "_fast_from_codes_and_verts", None)
    paths: list[Path] = []
    codes: dict[int, np.ndarray] = {}
    template: Path | None = None
    for xy in polygons:
        if not len(xy):
            paths.append(Path(xy))
            continue
        vertices = np.concatenate([xy, xy[:1]])
        if template is None or fast is None:
            template = Path(vertices, closed=True)
            codes.setdefault(len(vertices), template.codes)
            paths.append(template)
            continue
        shared = codes.get(len(vertices))
        if shared is None:
            shared = codes[len(vertices)] = Path(vertices, closed=True).codes
        paths.append(fast(vertices, shared, internals_from=template))
    return paths


def shade(ax: Axes, planes: Sequence[PlaneRegions], color: Any, alpha: float) -> None:
    """Shade the polygons of ``planes`` on ``ax`` in one ``color`` (no edges, under the curves)."""
    ax.add_collection(
        CompactPolygons(planes, facecolors=[color], edgecolors="none", alpha=alpha, zorder=1)
    )
