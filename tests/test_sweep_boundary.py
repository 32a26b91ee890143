"""Stability boundaries: contoured on the grid, refined onto max real exponent = 0."""

from __future__ import annotations

import numpy as np
import pytest

from rotorstab.sweep.boundary import RESIDUAL_LIMIT, find_boundaries, plane_axes
from rotorstab.sweep.case import parse_case
from rotorstab.sweep.point import max_real_exponent_at
from rotorstab.sweep.runner import run_sweep

# The smoke case's rotor on a coarse grid: the unstable band around omega_zeta ~ p.
CASE = """
name: plane
parameters:
  p: {start: 1.0, stop: 1.5, num: 6}
  omega_zeta: {start: 0.6, stop: 2.0, num: 8}
  mu: [0.0, 0.3]
solver:
  method: cheb
  tol: 1.0e-8
"""


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    case = parse_case(CASE)
    return case, run_sweep(case, tmp_path_factory.mktemp("plane"), workers=1)


def nu_independent(p: float, oz: float, mu: float) -> float:
    """ν by a different method (dop853) at a tight tolerance."""
    point = {"p": p, "omega_zeta": oz, "mu": mu}
    return max_real_exponent_at(point, "dop853", 1e-11, {}, False)


def on_lattice(value: float, grid: list[float]) -> bool:
    """Whether value is a grid value plus k / 2**j of the step to the next one."""
    i = int(np.searchsorted(grid, value, side="right")) - 1
    if i >= len(grid) - 1:
        return value == grid[-1]
    fraction = (value - grid[i]) / (grid[i + 1] - grid[i]) * 2**20
    return abs(fraction - round(fraction)) <= 1e-6


def test_boundary_points_lie_on_zero_by_an_independent_method(swept):
    case, result = swept
    curves = result.boundaries
    assert curves and [c.curve for c in curves] == list(range(len(curves)))
    assert {c.fixed["mu"] for c in curves} == {0.0, 0.3}
    grid_p, grid_oz = set(case.parameters["p"]), set(case.parameters["omega_zeta"])
    checked = 0
    for c in curves:
        assert list(c.fixed) == ["mu"]
        assert c.p.shape == c.omega_zeta.shape == c.residual.shape
        assert np.all(np.abs(c.residual) <= RESIDUAL_LIMIT)
        for p, oz in zip(c.p, c.omega_zeta, strict=True):
            # Refined along a side of a (refined) cell: one coordinate is a grid value
            # or a dyadic subdivision of a grid step.
            assert on_lattice(p, sorted(grid_p)) or on_lattice(oz, sorted(grid_oz))
            assert abs(nu_independent(p, oz, c.fixed["mu"])) <= 1e-7
            checked += 1
    assert checked >= 10


def test_the_unstable_band_is_inside_the_boundary(swept):
    # Along p = 1.2 at mu = 0 the boundary has two points bracketing omega_zeta ~ p.
    _, result = swept
    on_row = sorted(
        oz for c in result.boundaries if c.fixed["mu"] == 0.0
        for p, oz in zip(c.p, c.omega_zeta, strict=True) if p == 1.2
    )  # fmt: skip
    assert len(on_row) == 2 and on_row[0] < 1.2 < on_row[1]
    mid = 0.5 * (on_row[0] + on_row[1])
    assert nu_independent(1.2, mid, 0.0) > 0
    assert nu_independent(1.2, on_row[0] - 0.05, 0.0) < 0
    assert nu_independent(1.2, on_row[1] + 0.05, 0.0) < 0


def test_failed_points_are_masked_and_never_crossed(swept):
    case, result = swept
    points = [dict(r) for r in result.points]
    # Fail a node next to the boundary: p = 1.2, omega_zeta = 1.0 at mu = 0.
    (bad,) = [r for r in points if (r["p"], r["omega_zeta"], r["mu"]) == (1.2, 1.0, 0.0)]
    bad.update(status="failed", max_real_exponent=None, stable=None, reason="test")

    def touches_bad(curves):
        return [
            (p, oz) for c in curves if c.fixed["mu"] == 0.0
            for p, oz in zip(c.p, c.omega_zeta, strict=True)
            if (p == 1.2 and 0.8 <= oz <= 1.2) or (oz == 1.0 and 1.1 <= p <= 1.3)
        ]  # fmt: skip

    assert touches_bad(result.boundaries)  # the intact grid has vertices there
    curves, stats = find_boundaries(case, points, workers=1)
    assert stats["refined"] > 0
    assert touches_bad(curves) == []  # no vertex on an edge with the failed node at an end


def failing(point, method, tol, options, full_mbc):
    raise ArithmeticError("no model today")


def test_unrefinable_vertices_are_dropped_not_reported(swept):
    case, result = swept
    curves, stats = find_boundaries(case, result.points, workers=1, max_real=failing)
    assert curves == [] and stats["vertices"] > 0 and stats["dropped"] == stats["vertices"]


def test_no_boundaries_without_a_plane(tmp_path):
    case = parse_case("parameters:\n  omega_zeta: [0.8, 1.2]\n  mu: 0.0\n")
    assert plane_axes(case) is None
    result = run_sweep(case, tmp_path, workers=1)
    assert result.boundaries == [] and result.plane_axes is None
