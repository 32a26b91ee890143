"""Sweeps with the approximate method `averaged`: rows, boundaries and warnings say so."""

from __future__ import annotations

import numpy as np
import pytest

import rotorstab.model as model
from rotorstab.floquet import floquet
from rotorstab.sweep.approximate import APPROXIMATE_REASON, approximation_notes
from rotorstab.sweep.case import parse_case
from rotorstab.sweep.point import evaluate_point
from rotorstab.sweep.runner import run_sweep

POINT = {
    "blades": 3, "p": 1.1, "omega_zeta": 1.3, "mu": 0.3, "gamma": 5.0, "ct_sigma": 0.2,
    "sigma": 0.05, "cd0": 0.01, "hinge": "flap-lag", "zeta_beta": 0.0, "zeta_zeta": 0.0,
}  # fmt: skip

CASE = """
name: averaged-plane
parameters:
  blades: {blades}
  p: {{start: 1.0, stop: 1.3, num: 4}}
  omega_zeta: {{start: 0.9, stop: 1.7, num: 5}}
  mu: 0.3
solver:
  method: averaged
  full_mbc: {full_mbc}
"""


def test_an_averaged_row_says_approximate_and_has_no_estimate():
    row = evaluate_point(POINT, "averaged", 1e-8, {}, True)
    assert row["reason"].startswith(APPROXIMATE_REASON) and "approximate" in row["reason"]
    assert row["status"] in ("ok", "unstable")  # not suspect: Liouville is not checked
    assert row["error_estimate"] is None  # NaN in the result, empty in points.csv
    params = model.RotorParameters(**POINT)
    system = model.build_system(params, model.trim(params), full_mbc=True)
    assert row["max_real_exponent"] == floquet(system, "averaged").max_real_exponent
    # A Floquet method's row is not labelled.
    assert evaluate_point(POINT, "cheb", 1e-8, {}, True)["reason"] is None


def test_a_sweep_labels_its_boundaries_approximate(tmp_path):
    case = parse_case(CASE.format(blades=3, full_mbc="true"), "averaged.yaml")
    result = run_sweep(case, tmp_path, workers=1)
    assert all("approximate" in row["reason"] for row in result.points)
    assert any("approximate" in note and "boundaries" in note for note in result.notes)
    assert not any(note.startswith("warning") for note in result.notes)
    # The boundaries are found (on the averaged system) and lie where it changes sign.
    assert result.boundaries
    for curve in result.boundaries:
        assert np.all(np.abs(curve.residual) <= 1e-8)


@pytest.mark.parametrize(("blades", "full_mbc"), [(1, "true"), (2, "true"), (4, "false")])
def test_few_blades_or_no_mbc_warn(blades, full_mbc):
    case = parse_case(CASE.format(blades=blades, full_mbc=full_mbc), "averaged.yaml")
    warnings = [n for n in approximation_notes(case) if n.startswith("warning")]
    assert len(warnings) == 1 and "b >= 3" in warnings[0]


def test_floquet_methods_get_no_approximation_notes():
    case = parse_case(CASE.format(blades=1, full_mbc="false").replace("averaged\n", "cheb\n"), "c")
    assert case.method == "cheb" and approximation_notes(case) == []
