"""Blade cases: ``blade:`` and a swept ``rpm`` (rotorstab/sweep/blade_case.py).

The invariance: a blade case's row at each rpm is the row of a plain case with p and
omega_zeta set to the blade's first flap and lag frequency per rev at that speed
(computed here by the fan's mode tracking, ``FanData.rigid``, not by the case code) and
gamma to its Lock number. Bad input exits 2 with one line naming file, line and key.
"""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from rotorstab.blade import build_model, fan
from rotorstab.cli import app
from rotorstab.sweep.blade_file import load_blade
from rotorstab.sweep.case import load_case
from rotorstab.sweep.journal import JournalError
from rotorstab.sweep.runner import run_sweep

runner = CliRunner()
BLADE = Path(__file__).resolve().parent.parent / "configs" / "hingeless-blade.yaml"
SPEEDS = (250.0, 380.0)
COMMON = """\
  mu: 0.2
  ct_sigma: 0.1
solver: {method: cheb, tol: 1.0e-8}
output: {refine: off}
"""


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    shutil.copy(BLADE, tmp_path / "blade.yaml")
    return tmp_path


def _case(folder: Path, text: str, name: str = "case.yaml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open() as handle:
        return list(csv.DictReader(handle))


def _sweep(case: Path, out: Path):
    return runner.invoke(app, ["sweep", str(case), "--out", str(out), "--workers", "1"])


def test_rows_equal_plain_cases_at_the_blades_frequencies(folder: Path):
    case = _case(folder, f"blade: blade.yaml\nparameters:\n  rpm: {list(SPEEDS)}\n{COMMON}")
    result = _sweep(case, folder / "blade-out")
    assert result.exit_code == 0, result.output
    rows = _rows(folder / "blade-out" / "points.csv")
    assert [float(r["rpm"]) for r in rows] == list(SPEEDS)
    assert list(rows[0])[:3] == ["index", "rpm", "blades"]
    assert (folder / "blade-out" / "path.png").stat().st_size > 0

    # The blade's frequencies by the fan's mode tracking (another eigensolve, 12 modes:
    # equal to rounding); the plain cases then take the rows' own digits, so that the
    # rows must agree exactly.
    blade = load_blade(folder / "blade.yaml")
    tracked = fan(build_model(blade), np.array(SPEEDS), 8).rigid()
    p = [float(r["p"]) for r in rows]
    omega_zeta = [float(r["omega_zeta"]) for r in rows]
    np.testing.assert_allclose([p, omega_zeta], tracked, rtol=1e-12)
    assert float(rows[0]["gamma"]) == blade.lock_number()
    for k, rpm in enumerate(SPEEDS):
        plain = _case(folder, f"parameters:\n  p: {p[k]!r}\n  omega_zeta: {omega_zeta[k]!r}\n"
                      f"  gamma: {blade.lock_number()!r}\n{COMMON}", f"plain{k}.yaml")  # fmt: skip
        result = _sweep(plain, folder / f"plain{k}")
        assert result.exit_code == 0, result.output
        (expected,) = _rows(folder / f"plain{k}" / "points.csv")
        got = dict(rows[k])
        assert float(got.pop("rpm")) == rpm
        got.pop("index"), expected.pop("index")
        assert got == expected  # every column, to the last digit


def test_resume_reads_back_and_an_edited_blade_is_a_different_case(folder: Path):
    case_path = _case(folder, f"blade: blade.yaml\nparameters:\n  rpm: {list(SPEEDS)}\n{COMMON}")
    out = folder / "out"
    first = run_sweep(load_case(case_path), out, workers=1)
    assert first.resumed == 0
    again = run_sweep(load_case(case_path), out, workers=1)
    assert again.resumed == len(SPEEDS)
    assert [r["p"] for r in again.points] == [r["p"] for r in first.points]
    text = (folder / "blade.yaml").read_text().replace("5.5e4,  5.5e4]", "5.0e4,  5.0e4]")
    (folder / "blade.yaml").write_text(text)
    edited = load_case(case_path)
    assert edited.digest() != first.case.digest()
    with pytest.raises(JournalError):
        run_sweep(edited, out, workers=1)


def test_a_crossing_along_rpm_is_where_the_plain_rotor_is_neutral(folder: Path):
    # Refinement and the boundary's root finding make points at new speeds: their p
    # and omega_zeta must follow (else the root is not a root of the blade's rotor).
    case = _case(folder, "blade: blade.yaml\nparameters:\n  rpm: {start: 120, stop: 140, num: 3}\n"
                 "  mu: 0.0\n  ct_sigma: 0.3\n")  # fmt: skip
    result = run_sweep(load_case(case), folder / "out", workers=1)
    (crossing,) = result.crossings
    assert crossing.key == "rpm" and 120 < crossing.value < 140
    blade = load_blade(folder / "blade.yaml")
    p, omega_zeta = (
        a.tolist() for a in fan(build_model(blade), np.array([crossing.value]), 8).rigid()
    )
    plain = _case(folder, f"parameters:\n  p: {p[0]!r}\n  omega_zeta: {omega_zeta[0]!r}\n"
                  f"  gamma: {blade.lock_number()!r}\n  mu: 0.0\n  ct_sigma: 0.3\n"
                  "output: {refine: off}\n", "plain.yaml")  # fmt: skip
    (row,) = run_sweep(load_case(plain), folder / "plain", workers=1).points
    assert abs(row["max_real_exponent"]) < 1e-7
    # Not a grid speed: the root finder made the points there (|nu| ~ 1e-3 at the grid).
    assert all(abs(crossing.value - v) > 1.0 for v in (120.0, 130.0, 140.0))


_B = "blade: blade.yaml\nparameters:\n  rpm: 300\n"


@pytest.mark.parametrize(
    ("text", "line", "key", "words"),
    [
        ("parameters:\n  rpm: [300]\n", 2, "parameters.rpm", "only with a blade"),
        (_B + "  p: 1.1\n", 4, "parameters.p", "given by the blade"),
        (_B + "  omega_zeta: 0.7\n", 4, "parameters.omega_zeta", "given by the blade"),
        (_B + "  gamma: 5\n", 4, "parameters.gamma", "given by the blade"),
        (_B.replace("blade.yaml", "missing.yaml"), 1, "blade", "blade file not found"),
        ("blade: blade.yaml\nparameters:\n  mu: 0.1\n", 1, "parameters.rpm", "missing"),
        (_B.replace("300", "[300, -5]"), 3, "parameters.rpm", "not a rotor speed"),
        (_B.replace("300", "[300, 300]"), 3, "parameters.rpm", "values repeat"),
        (_B.replace("blade.yaml", "[a, b]"), 1, "blade", "expected a single value"),
    ],
)
def test_bad_input_exits_2_naming_file_line_and_key(folder, text, line, key, words):
    case = _case(folder, text)
    result = _sweep(case, folder / "out")
    assert result.exit_code == 2, result.output
    message = result.output.strip().splitlines()[-1]
    assert message.startswith(f"rotorstab: error: {case}:{line}: {key}: "), message
    assert words in message
    assert "Traceback" not in result.output
    assert not (folder / "out" / "points.csv").exists()


def test_an_error_inside_the_blade_file_names_the_blade_file(folder: Path):
    (folder / "blade.yaml").write_text(BLADE.read_text().replace("radius: 5.0", "radius: -5.0"))
    case = _case(folder, "blade: blade.yaml\nparameters:\n  rpm: 300\n")
    result = _sweep(case, folder / "out")
    assert result.exit_code == 2, result.output
    assert f"{folder / 'blade.yaml'}:" in result.output and "radius" in result.output


@pytest.mark.parametrize("command", [["onset", "--vary", "mu"], ["compare"]])
def test_onset_and_compare_refuse_a_blade_case(folder: Path, command: list[str]):
    # They vary model keys themselves: a blade case's p, omega_zeta would not follow rpm.
    case = _case(folder, "blade: blade.yaml\nparameters:\n  rpm: 250\n  mu: [0.0, 0.3]\n")
    result = runner.invoke(app, [command[0], str(case), *command[1:], "--out", str(folder / "o")])
    assert result.exit_code == 2, result.output
    assert f"{case}: blade: a blade case" in result.output
    assert not (folder / "o").exists()


def test_output_map_is_read_at_load_and_refused_without_blade(folder: Path):
    (folder / "map").mkdir()
    (folder / "map" / "boundary.csv").write_text(
        "curve,mu,p,omega_zeta\n0,0.0,1.1,0.9\n0,0.0,1.3,1.2\n1,0.0,1.2,1.5\n1,0.0,1.4,1.7\n"
    )
    text = f"blade: blade.yaml\nparameters:\n  rpm: [250, 300]\n{COMMON}"
    case = load_case(_case(folder, text.replace("{refine: off}", "{refine: off, map: map}")))
    curves = case.blade.map_curves
    assert sorted(curves) == ["mu=0.0#0", "mu=0.0#1"]
    np.testing.assert_array_equal(curves["mu=0.0#1"], [[1.2, 1.5], [1.4, 1.7]])
    result = _sweep(folder / "case.yaml", folder / "out")
    assert result.exit_code == 0, result.output
    assert (folder / "out" / "path.png").stat().st_size > 0
    for bad, words in (("map: nothing", "no such file"), ("map: blade.yaml", "no curve")):
        path = _case(folder, text.replace("{refine: off}", "{refine: off, " + bad + "}"))
        result = _sweep(path, folder / "out2")
        assert result.exit_code == 2 and f"{path}:7: output.map: " in result.output
        assert words in result.output
    plain = _case(folder, "parameters:\n  mu: 0.1\noutput:\n  map: map\n", "plain.yaml")
    result = _sweep(plain, folder / "out3")
    assert result.exit_code == 2 and f"{plain}:4: output.map: " in result.output
