"""The unstable regions kept as compact arrays per plane, and their shading.

Checked against independent values: the shaded area of a disc-shaped unstable region
against π r² (the exact area, to the cells' chord error), the polygons read back
against the ones added (every float bit for bit), and the shading's pixels against a
plain ``PolyCollection`` of the same polygons.
"""

from __future__ import annotations

import io

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure

from rotorstab.output.shading import shade
from rotorstab.sweep.boundary import trace
from rotorstab.sweep.refine import Axis, Mesh, refine_meshes
from rotorstab.sweep.regions import PlaneRegions, RegionsBuilder

RADIUS = 0.3


def _nu(x: float, y: float) -> float:
    """ν ≥ 0 exactly inside the disc of radius RADIUS about (0.5, 0.5)."""
    return RADIUS**2 - (x - 0.5) ** 2 - (y - 0.5) ** 2


def _disc_mesh(fixed: dict) -> Mesh:
    xs, ys = np.linspace(0.0, 1.0, 11), np.linspace(0.0, 1.0, 9)
    nu = np.array([[_nu(x, y) for x in xs] for y in ys])
    axes = [Axis.over("x", xs, 1e-2), Axis.over("y", ys, 1e-2)]
    return Mesh(axes, fixed, nu, np.full_like(nu, np.nan))


def _values(points, *args):
    return [_nu(p["x"], p["y"]) for p in points]


def _area(xy: np.ndarray) -> float:
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def test_polygons_read_back_bit_for_bit_in_order():
    rng = np.random.default_rng(7)
    added = []
    builder = RegionsBuilder({"mu": 0.25})
    for n in (3, 7, 4, 5, 3):
        xs, ys = rng.normal(size=n).tolist(), rng.normal(size=n).tolist()
        xs[0], ys[-1] = -0.0, 5e-324  # a signed zero and a denormal keep their bits
        builder.add(xs, ys)
        added.append((xs, ys))
    plane = builder.build()
    assert isinstance(plane, PlaneRegions) and len(plane) == len(added)
    assert plane.fixed == {"mu": 0.25}
    for (xs, ys), xy, region in zip(added, plane.polygons(), plane.regions(), strict=True):
        for got in (xy[:, 0], region.x):
            assert got.tobytes() == np.array(xs).tobytes()
        for got in (xy[:, 1], region.y):
            assert got.tobytes() == np.array(ys).tobytes()
    assert plane.polygon(1).tobytes() == np.column_stack(added[1]).tobytes()
    assert RegionsBuilder({}).build() is None  # a plane with nothing unstable: no entry


def test_the_traced_shading_covers_the_unstable_disc():
    meshes = [_disc_mesh({"mu": 0.0}), _disc_mesh({"mu": 0.1})]
    refine_meshes(meshes, lambda requests: [(_nu(*m.coordinates(n)), np.nan) for m, n in requests])
    _, stats = trace(meshes, (), 1e-12, evaluate=_values)
    planes = stats["regions"]
    assert [p.fixed for p in planes] == [{"mu": 0.0}, {"mu": 0.1}]
    for plane in planes:
        # Cells partly inside are cut at the refined crossings: the polygons together are
        # the disc with chords for arcs, so the area is π r² less a little.
        area = sum(_area(xy) for xy in plane.polygons())
        assert area == pytest.approx(np.pi * RADIUS**2, rel=0.03)
        assert area < np.pi * RADIUS**2
        inside = np.hypot(plane.xy[:, 0] - 0.5, plane.xy[:, 1] - 0.5)
        assert inside.max() <= RADIUS + 1e-9  # every vertex in the closed disc


def _png(draw) -> bytes:
    fig = Figure(figsize=(3, 3))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    draw(ax)
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=80)
    return buffer.getvalue()


def test_the_shading_draws_the_pixels_of_a_poly_collection():
    meshes = [_disc_mesh({"mu": 0.0}), _disc_mesh({"mu": 0.1})]
    _, stats = trace(meshes, (), 1e-12, evaluate=_values)
    planes = stats["regions"]
    assert sum(len(p) for p in planes) > 20
    polygons = [np.column_stack([r.x, r.y]) for p in planes for r in p.regions()]

    def plain(ax):
        ax.add_collection(PolyCollection(polygons, facecolors=["tab:blue"], edgecolors="none",
                                         alpha=0.2, zorder=1))  # fmt: skip

    def compact(ax):
        shade(ax, planes, "tab:blue", 0.2)

    assert _png(compact) == _png(plain)
    assert _png(compact) != _png(lambda ax: shade(ax, planes[:1], "tab:blue", 0.2))
