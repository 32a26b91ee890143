"""rotorstab.sweep.diff on hand-written folders: float matching, boundary distances."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from rotorstab.sweep.diff import DiffError, diff_folders


def folder(root: Path, name: str, points: list[tuple], boundary: list[tuple] | None = None):
    """A result folder with the minimal columns: (p, omega_zeta, status, nu) rows."""
    path = root / name
    path.mkdir()
    lines = ["p,omega_zeta,status,max_real_exponent,some_new_column"]
    lines += [f"{p!r},{w!r},{s},{'' if nu is None else repr(nu)},x" for p, w, s, nu in points]
    (path / "points.csv").write_text("\n".join(lines) + "\n")
    if boundary is not None:
        rows = ["curve,p,omega_zeta"] + [f"{c},{p!r},{w!r}" for c, p, w in boundary]
        (path / "boundary.csv").write_text("\n".join(rows) + "\n")
    return path


def grid(ps, ws, nu=-0.01):
    return [(p, w, "ok", nu) for p in ps for w in ws]


def test_floats_match_relative_to_the_spacing(tmp_path):
    old = folder(tmp_path, "old", grid([0.1, 0.2, 0.3], [1.0]))
    new = folder(tmp_path, "new", grid([0.1, 0.2, 0.1 + 0.2], [1.0]))
    assert 0.1 + 0.2 != 0.3
    result = diff_folders(old, new)
    assert result.exit_code == 0 and result.common == 3
    # 1e-11 apart is a rounding error on a grid of spacing 0.1, but not on one of 1e-7.
    old = folder(tmp_path, "old2", grid([1.0, 1.0000001], [1.0]))
    new = folder(tmp_path, "new2", grid([1.0, 1.0000001 + 1e-11], [1.0]))
    result = diff_folders(old, new)
    assert result.exit_code == 2 and result.common == 1
    assert result.grid_notes == ["p: 2 values in OLD, 2 in NEW, 1 in common; only in OLD: 1;"
                                 " only in NEW: 1"]  # fmt: skip


def test_exponent_changes_against_tol(tmp_path):
    old = folder(tmp_path, "old", grid([1.0, 1.2], [0.8, 1.0]))
    rows = grid([1.0, 1.2], [0.8, 1.0])
    rows[3] = (1.2, 1.0, "ok", -0.01 + 3e-6)
    new = folder(tmp_path, "new", rows)
    result = diff_folders(old, new, 1e-6)
    assert result.exit_code == 1 and result.exponent_changes == 1
    assert math.isclose(result.largest_delta, 3e-6, rel_tol=1e-9)
    assert diff_folders(old, new, 1e-5).exit_code == 0


def test_failed_points_with_no_exponent_are_equal_to_each_other(tmp_path):
    rows = [(1.0, 1.0, "failed", None), (1.0, 1.2, "ok", -0.1)]
    assert diff_folders(folder(tmp_path, "a", rows), folder(tmp_path, "b", rows)).exit_code == 0


def test_boundary_distance_is_to_the_polyline_not_its_vertices(tmp_path):
    points = grid([1.0, 2.0], [0.5, 1.5])
    old = folder(tmp_path, "old", points, [(0, 1.0, 1.0), (0, 2.0, 1.0)])
    # NEW's middle vertex is 0.003 above OLD's segment (and 0.5 from either OLD vertex);
    # OLD's vertices lie on NEW's polyline.
    new = folder(tmp_path, "new", points, [(0, 1.0, 1.0), (0, 1.5, 1.003), (0, 2.0, 1.0)])
    result = diff_folders(old, new, 0.002)
    assert result.exit_code == 1 and result.boundary_moved == 1
    (moved,) = result.differences
    assert moved.kind == "boundary_new" and moved.values == {"p": 1.5, "omega_zeta": 1.003}
    assert math.isclose(moved.distance, 0.003, rel_tol=1e-9)
    assert diff_folders(old, new, 0.004).exit_code == 0


def test_a_boundary_in_one_folder_only_is_a_difference(tmp_path):
    points = grid([1.0, 2.0], [0.5, 1.5])
    old = folder(tmp_path, "old", points)
    new = folder(tmp_path, "new", points, [(0, 1.0, 1.0), (0, 2.0, 1.0)])
    result = diff_folders(old, new)
    assert result.exit_code == 1 and result.boundary_moved == 2
    assert result.largest_move == math.inf and "boundary.csv only in NEW" in result.notes


def test_repeated_points_and_bad_values_are_refused(tmp_path):
    old = folder(tmp_path, "old", grid([1.0], [1.0]))
    twice = folder(tmp_path, "twice", grid([1.0], [1.0]) * 2)
    with pytest.raises(DiffError, match="appears twice"):
        diff_folders(old, twice)
    bad = folder(tmp_path, "bad", [(1.0, 1.0, "ok", -0.1)])
    (bad / "points.csv").write_text("p,omega_zeta,status,max_real_exponent\nx,1.0,ok,-0.1\n")
    with pytest.raises(DiffError, match=r"points.csv:2: p: 'x' is not a parameter value"):
        diff_folders(old, bad)
