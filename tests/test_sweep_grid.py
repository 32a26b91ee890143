"""Grid order: table order of keys, the last key varies fastest (like nested loops)."""

from __future__ import annotations

from rotorstab.model import PARAMETERS
from rotorstab.sweep.case import parse_case
from rotorstab.sweep.grid import grid_points, grid_shape

CASE = """
parameters:
  hinge: [flap-lag, lag-flap]      # written first, but last in the table
  omega_zeta: [0.5, 0.6, 0.7]
  p: [1.0, 1.1]
  mu: 0.1
"""


def test_grid_order_is_nested_loops_in_table_order():
    case = parse_case(CASE)
    expected = []
    # Table order: blades, p, omega_zeta, mu, ..., hinge, zeta_beta, zeta_zeta.
    for p in (1.0, 1.1):
        for oz in (0.5, 0.6, 0.7):
            for hinge in ("flap-lag", "lag-flap"):
                expected.append((p, oz, hinge))
    points = grid_points(case)
    assert [(pt["p"], pt["omega_zeta"], pt["hinge"]) for pt in points] == expected
    assert all(list(pt) == list(PARAMETERS) for pt in points)
    assert all(pt["mu"] == 0.1 and pt["blades"] == 1 for pt in points)
    # ... then the model options (precone … theta1s) and the inflow, one value each.
    assert grid_shape(case) == (1, 2, 3, 1, 1, 1, 1, 1, 2, 1, 1) + (1,) * 10


def test_a_case_without_sweeps_has_one_point():
    points = grid_points(parse_case("name: one\n"))
    assert len(points) == 1
    assert points[0] == {k: spec.default for k, spec in PARAMETERS.items()}
