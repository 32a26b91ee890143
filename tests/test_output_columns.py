"""Output files a reader understands: every column documented, rows that stand alone.

The documentation (docs/outputs.md) must list every column the files have; boundary.csv
and exponents.csv carry the fixed parameters too; ``method`` says what ran.
"""

from __future__ import annotations

import csv
import re
from pathlib import Path

from typer.testing import CliRunner

from rotorstab.cli import app
from rotorstab.model import PARAMETERS

ROOT = Path(__file__).resolve().parent.parent
CASE = """\
name: columns
parameters:
  blades: 1
  p: [1.0, 1.3]
  omega_zeta: [0.9, 1.2, 1.5]
  mu: 0.0
  gamma: 5.0
solver:
  tol: 1.0e-8
"""


def _sweep(tmp_path, text=CASE):
    path = tmp_path / "case.yaml"
    path.write_text(text)
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["sweep", str(path), "--out", str(out), "--quiet"])
    assert result.exit_code == 0, result.output
    return out, result.output


def _read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _documented(section: str) -> set[str]:
    text = (ROOT / "docs" / "outputs.md").read_text()
    part = text.split(f"## {section}", 1)[1].split("\n## ", 1)[0]
    names = set()
    for line in part.splitlines():
        if line.startswith("| `"):
            cell = line.split("|")[1]
            names |= set(re.findall(r"`([a-z_0-9]+)`", cell))
            if "…" in cell:  # a range of parameter columns, "`blades` … `zeta_zeta`"
                names |= set(PARAMETERS)
    return names


def test_every_column_is_documented_and_fixed_parameters_are_in_every_file(tmp_path):
    out, _ = _sweep(tmp_path)
    files = {"points.csv": "points.csv", "exponents.csv": "exponents.csv"}
    files["boundary.csv"] = "boundary.csv"
    for name, section in files.items():
        rows = _read(out / name)
        assert rows, name
        columns = set(rows[0])
        assert columns <= _documented(section), (name, columns - _documented(section))
    exponents = _read(out / "exponents.csv")
    assert {"mu", "gamma", "hinge", "blades"} <= set(exponents[0])
    assert all(row["mu"] == "0.0" and row["gamma"] == "5.0" for row in exponents)
    boundary = _read(out / "boundary.csv")
    # Hover: the unstable band of the flap-lag blade near ω_ζ = p (Kaza & Kvaternik 1979).
    assert {"mu", "gamma", "ct_sigma", "hinge"} <= set(boundary[0])
    assert all(row["mu"] == "0.0" for row in boundary)


def test_hover_rows_say_the_matrix_exponential_ran(tmp_path):
    out, _ = _sweep(tmp_path)
    points = _read(out / "points.csv")
    assert {row["method"] for row in points} == {"cheb/expm"}
    assert all(row["work"].endswith("terms=0") for row in points)


def test_a_single_point_prints_its_exponent_and_status_and_labels_its_times(tmp_path):
    text = CASE.replace("p: [1.0, 1.3]", "p: 1.0").replace("omega_zeta: [0.9, 1.2, 1.5]", "")
    out, output = _sweep(tmp_path, text.replace("mu: 0.0", "mu: 0.3"))
    assert "1 point:" in output and "1 points" not in output
    assert "= run.json total_s" in output
    row = _read(out / "points.csv")[0]
    assert row["method"] == "cheb"  # forward flight: the expansion, not expm
    shown = re.search(r"max real exponent ν/Ω = (\S+), status (\w+)", output)
    assert shown and float(shown.group(1)) == float(row["max_real_exponent"])
    assert shown.group(2) == row["status"]
