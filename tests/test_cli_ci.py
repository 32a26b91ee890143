"""CI use end to end: `sweep` with expectations (exit 0/1/2/130, junit.xml, summary.md)
and `rotorstab diff` (exit 0/1/2, the table, diff.csv) on a tiny real sweep.

The expectations are derived independently of the sweep: each named point's largest
real exponent is computed with scipy's rk45 through the library, not read from the
sweep's own output.
"""

from __future__ import annotations

import csv
import random
import re
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rotorstab import floquet
from rotorstab.cli import app
from rotorstab.model import RotorParameters, build_system, trim
from rotorstab.sweep import runner as sweep_runner

runner = CliRunner()

GRID = """\
name: ci-tiny
parameters:
  p: [1.0, 1.2]
  omega_zeta: [0.9, 1.2, 1.5]
  mu: [0.0, 0.4]
solver:
  tol: 1.0e-8
"""


def nu_rk45(p: float, omega_zeta: float, mu: float) -> float:
    rotor = RotorParameters(p=p, omega_zeta=omega_zeta, mu=mu)
    return floquet(build_system(rotor, trim(rotor)), "rk45", tol=1e-9).max_real_exponent


@pytest.fixture(scope="module")
def reference() -> dict[tuple, float]:
    points = ((1.0, 0.9, 0.0), (1.0, 1.2, 0.0), (1.0, 1.5, 0.4), (1.2, 1.5, 0.4))
    return {pt: nu_rk45(*pt) for pt in points}


def sweep(tmp_path: Path, expect: str, name: str = "out"):
    case = tmp_path / f"{name}.yaml"
    case.write_text(GRID + expect)
    out = tmp_path / name
    result = runner.invoke(app, ["sweep", str(case), "-o", str(out), "-j", "1", "-q"])
    return result, out


def failure_lines(result) -> list[str]:
    return [ln for ln in result.stderr.splitlines() if ln.startswith("rotorstab: expectation")]


def junit(out: Path) -> ET.Element:
    return ET.parse(out / "junit.xml").getroot()


# ----------------------------------------------------------------------------- sweep
def test_met_expectations_exit_0_with_reports(tmp_path, reference):
    stable, unstable = reference[(1.0, 0.9, 0.0)], reference[(1.0, 1.2, 0.0)]
    assert stable < 0 < unstable  # the premise: one point on each side
    result, out = sweep(tmp_path, f"""\
expect:
  stable: any
  points:
    - {{p: 1.0, omega_zeta: 0.9, mu: 0.0, stable: true,
       max_real_exponent: {{min: {stable - 1e-6!r}, max: {stable + 1e-6!r}}}}}
    - {{p: 1.0, omega_zeta: 1.2, mu: 0.0, stable: false}}
""")  # fmt: skip
    assert result.exit_code == 0, result.output
    assert failure_lines(result) == []
    root = junit(out)
    suite = root.find("testsuite")
    assert root.get("tests") == suite.get("tests") == "3" and suite.get("failures") == "0"
    cases = suite.findall("testcase")
    assert [c.get("line") for c in cases] == ["9", "11", "13"]  # GRID is 7 lines
    assert all(c.find("failure") is None for c in cases)
    summary = (out / "summary.md").read_text()
    assert "**PASS**: all 3 expectations met" in summary
    assert "| 12 |" in summary  # the point count in the counts table
    assert f"`{out / 'boundary.png'}`" in summary
    assert (out / "run.json").is_file()


def test_failed_expectations_exit_1_one_line_each_and_outputs_written(tmp_path, reference):
    assert reference[(1.0, 1.2, 0.0)] > 0.001  # so the grid-wide bound must fail
    result, out = sweep(tmp_path, """\
expect:
  max_real_exponent: {max: 0.001}
  points:
    - {p: 1.0, omega_zeta: 1.2, mu: 0.0, stable: true}
    - {p: 1.0, omega_zeta: 0.9, stable: true}
""")  # fmt: skip
    assert result.exit_code == 1, result.output
    lines = failure_lines(result)
    assert len(lines) == 2
    head = f"rotorstab: expectation failed: {tmp_path / 'out.yaml'}:9: expect.max_real_exponent:"
    assert lines[0].startswith(f"{head} expected max_real_exponent <= 0.001")
    assert "point 2 (p=1, omega_zeta=1.2, mu=0) (unstable, max_real_exponent = 0.00" in lines[0]
    assert ":11: expect.points[0]: expected p=1, omega_zeta=1.2, mu=0: stable true" in lines[1]
    for name in ("points.csv", "exponents.csv", "boundary.csv", "boundary.png", "run.json"):
        assert (out / name).is_file(), name
    suite = junit(out).find("testsuite")
    assert suite.get("tests") == "3" and suite.get("failures") == "2"
    failures = [c.find("failure") for c in suite.findall("testcase")]
    assert [f is not None for f in failures] == [True, True, False]
    assert failures[1].get("message") == lines[1].removeprefix("rotorstab: expectation failed: ")
    assert "**FAIL**: 2 of 3 expectations failed" in (out / "summary.md").read_text()


def test_a_case_without_expectations_writes_no_reports(tmp_path):
    result, out = sweep(tmp_path, "")
    assert result.exit_code == 0, result.output
    assert not (out / "junit.xml").exists() and not (out / "summary.md").exists()


def test_bad_expectations_exit_2_before_any_work(tmp_path):
    result, out = sweep(tmp_path, "expect:\n  points:\n    - {p: 1.1, stable: true}\n")
    assert result.exit_code == 2
    assert result.stderr.strip() == (
        f"rotorstab: error: {tmp_path / 'out.yaml'}:10: expect.points[0].p: 1.1 is not on the"
        " grid; allowed: the values of p on the grid: 1, 1.2"
    )
    assert not out.exists()


def test_interrupted_sweep_with_expectations_exits_130(tmp_path, monkeypatch):
    def interrupted(case, out_dir, *, workers, progress, **_):
        progress(3, 12)
        raise KeyboardInterrupt

    monkeypatch.setattr(sweep_runner, "run_sweep", interrupted)
    result, out = sweep(tmp_path, "expect:\n  stable: all\n")
    assert result.exit_code == 130
    assert failure_lines(result) == [] and not (out / "junit.xml").exists()


# ----------------------------------------------------------------------------- diff
@pytest.fixture(scope="module")
def baseline(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("baseline")
    result, out = sweep(tmp, "")
    assert result.exit_code == 0, result.output
    return out


def copy(baseline: Path, tmp_path: Path, name: str = "new") -> Path:
    return Path(shutil.copytree(baseline, tmp_path / name))


def edit_csv(path: Path, change) -> None:
    with path.open(newline="") as handle:
        reader = csv.DictReader(handle)
        header, rows = list(reader.fieldnames), list(reader)
    header, rows = change(header, rows)
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, header, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)


def diff(*args: str):
    return runner.invoke(app, ["diff", *args])


def diff_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def test_identical_folders_are_equal(baseline, tmp_path):
    new = copy(baseline, tmp_path)
    result = diff(str(baseline), str(new))
    assert result.exit_code == 0, result.output
    assert result.stdout.strip().splitlines()[-1] == "rotorstab diff: equal within 1e-06"
    assert "points compared (common)" in result.stdout and diff_rows(new / "diff.csv") == []


def test_order_extra_columns_refined_rows_and_float_noise_do_not_matter(baseline, tmp_path):
    new = copy(baseline, tmp_path)

    already = sum(row.get("refined") == "true" for row in diff_rows(baseline / "points.csv"))

    def change(header, rows):
        for row in rows:  # 0.30000000000000004-style noise: far below the spacing
            row["omega_zeta"] = repr(float(row["omega_zeta"]) * (1 + 3e-16) + 1e-15)
            row["extra_column"], row["refined"] = "flap", row.get("refined") or "false"
        grid = [row for row in rows if row["refined"] == "false"]
        refined = dict(grid[0], p="1.1", refined="true", status="failed", max_real_exponent="")
        random.Random(1).shuffle(rows)
        extra = [c for c in ("extra_column", "refined") if c not in header]
        return [*header, *extra], [*rows, refined]

    edit_csv(new / "points.csv", change)
    result = diff(str(baseline), str(new))
    assert result.exit_code == 0, result.output
    assert f"note: {already + 1} refined rows of NEW not compared as points" in result.stdout


def test_changed_exponent_verdict_and_missing_point_exit_1(baseline, tmp_path):
    new = copy(baseline, tmp_path)

    def change(header, rows):
        rows[4]["max_real_exponent"] = repr(float(rows[4]["max_real_exponent"]) + 1e-5)
        rows[7]["status"] = "suspect"
        return header, [r for i, r in enumerate(rows) if i != 9]

    edit_csv(new / "points.csv", change)
    result = diff(str(baseline), str(new), "--out", str(tmp_path / "d.csv"))
    assert result.exit_code == 1, result.output
    rows = diff_rows(tmp_path / "d.csv")
    # Grid order p, omega_zeta, mu (last fastest): rows 4, 7 and 9 are these points.
    assert sorted((r["kind"], r["p"], r["omega_zeta"], r["mu"]) for r in rows) == [
        ("exponent", "1.0", "1.5", "0.0"),
        ("only_old", "1.2", "1.2", "0.4"),
        ("status", "1.2", "0.9", "0.4"),
    ]
    assert abs(float(next(r for r in rows if r["kind"] == "exponent")["delta"]) - 1e-5) < 1e-12
    assert result.stdout.strip().splitlines()[-1].startswith("rotorstab diff: different: 3")
    # The same exponent change is within a larger T (the status and the point are not).
    result = diff(str(baseline), str(new), "--tol", "1e-4")
    assert result.exit_code == 1 and "different: 2" in result.stdout


def test_moved_boundary_exit_1_within_tol_exit_0(baseline, tmp_path):
    new = copy(baseline, tmp_path)

    def change(header, rows):
        rows[0]["p"] = repr(float(rows[0]["p"]) + 1e-3)  # off the polyline by about 1e-3
        return header, rows

    edit_csv(new / "boundary.csv", change)
    result = diff(str(baseline), str(new))
    assert result.exit_code == 1, result.output
    kinds = {r["kind"] for r in diff_rows(new / "diff.csv")}
    assert "boundary_new" in kinds
    assert diff(str(baseline), str(new), "--tol", "2e-3").exit_code == 0


def test_different_grids_say_so_compare_common_points_and_exit_2(baseline, tmp_path):
    new = copy(baseline, tmp_path)
    edit_csv(new / "points.csv", lambda h, rows: (h, [r for r in rows if r["p"] == "1.0"]))
    result = diff(str(baseline), str(new))
    assert result.exit_code == 2, result.output
    assert (
        "grids differ: p: 2 values in OLD, 1 in NEW, 1 in common; only in OLD: 1.2" in result.stdout
    )
    assert re.search(r"points compared \(common\) +6\n", result.stdout)
    assert "rotorstab diff: not comparable" in result.stdout
    assert len(diff_rows(new / "diff.csv")) == 6  # the six points only in OLD


@pytest.mark.parametrize("broken", ["missing", "no_points", "bad_header", "tol"])
def test_folders_that_cannot_be_compared_exit_2_with_one_line(baseline, tmp_path, broken):
    new = copy(baseline, tmp_path)
    args = [str(baseline), str(new)]
    if broken == "missing":
        args[1] = str(tmp_path / "nowhere")
    elif broken == "no_points":
        (new / "points.csv").unlink()
    elif broken == "bad_header":
        (new / "points.csv").write_text("a,b\n1,2\n")
    else:
        args += ["--tol", "-1"]
    result = diff(*args)
    assert result.exit_code == 2
    (line,) = result.stderr.strip().splitlines()
    assert line.startswith("rotorstab: error: ") and "allowed:" in line


def test_a_parameter_column_only_in_one_folder_is_compared_at_its_default(baseline, tmp_path):
    # OLD as written by a version without zeta_zeta (which then was 0, its default).
    old = copy(baseline, tmp_path, "old")

    def drop(header, rows):
        return [h for h in header if h != "zeta_zeta"], [
            {k: v for k, v in r.items() if k != "zeta_zeta"} for r in rows
        ]

    edit_csv(old / "points.csv", drop)
    new = copy(baseline, tmp_path)
    result = diff(str(old), str(new))
    assert result.exit_code == 0, result.output
    assert "zeta_zeta: a column of NEW only; its rows at the default 0.0" in result.stdout

    def damped(header, rows):
        return header, [dict(r, zeta_zeta="0.01") for r in rows]

    edit_csv(new / "points.csv", damped)
    result = diff(str(old), str(new))
    assert result.exit_code == 2 and "grids differ: zeta_zeta" in result.stdout


def test_points_may_name_fixed_parameters(tmp_path, reference):
    # blades and hinge are not swept: a point naming them still matches every p and mu.
    assert reference[(1.0, 0.9, 0.0)] < 0
    assert reference[(1.0, 1.5, 0.4)] > 0 and reference[(1.2, 1.5, 0.4)] > 0
    result, _out = sweep(tmp_path, """\
expect:
  points:
    - {blades: 1, hinge: flap-lag, p: 1.0, omega_zeta: 0.9, mu: 0.0, stable: true}
    - {blades: 1, hinge: flap-lag, omega_zeta: 1.5, mu: 0.4, stable: true}
""")  # fmt: skip
    assert result.exit_code == 1, result.output
    (line,) = failure_lines(result)
    # omega_zeta = 1.5 at mu = 0.4 is unstable for both p (rk45 above).
    assert ":11: expect.points[1]" in line and "2 of 2 points fail" in line
