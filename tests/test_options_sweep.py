"""The model options in sweeps: batch engine vs one-point path, CLI errors and help.

Independent values: the one-point path (scalar trim, exact Fourier series, the
``cheb-direct`` method on the system with its own mass matrix) and DOP853 for the
batch engine's rows of option points; the help text against the parameter table.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from rotorstab import floquet
from rotorstab.cli import app
from rotorstab.model import PARAMETERS, RotorParameters, build_system, trim
from rotorstab.sweep.batch import evaluate_items

runner = CliRunner()

OPTION_POINTS = [
    {"p": 1.1, "omega_zeta": 0.7, "mu": 0.3, "precone": 0.05},
    {"p": 1.2, "omega_zeta": 1.1, "mu": 0.4, "kp_beta": 0.5, "kp_zeta": -0.2},
    {"p": 1.15, "omega_zeta": 0.5, "mu": 0.2, "elastic_coupling": 0.6},
    {"p": 1.3, "omega_zeta": 1.3, "mu": 0.35, "inertia": "exact", "hinge": "lag-flap"},
    {"p": 1.05, "omega_zeta": 1.4, "mu": 0.0, "inertia": "exact", "elastic_coupling": 1.0,
     "kp_zeta": 0.3, "precone": -0.02},
    {"p": 1.2, "omega_zeta": 0.9, "mu": 0.3, "trim": "moment-periodic", "inertia": "exact"},
]  # fmt: skip


def _grid(points):
    return [RotorParameters(**pt).as_dict() for pt in points]


def test_option_rows_of_the_batch_engine_match_an_integrator():
    items = list(enumerate(_grid(OPTION_POINTS)))
    entries = evaluate_items(items, "cheb", 1e-10, {}, False)
    for (_, point), entry in zip(items, entries, strict=True):
        row = entry["row"]
        assert row["status"] in ("ok", "unstable"), row["reason"]
        if point["trim"] == "moment" and point["mu"] > 0:
            assert row["work"].startswith("subintervals=4;")  # the batch engine's row
        params = RotorParameters(**point)
        state = trim(params)
        assert row["theta0"] == pytest.approx(state.theta0, abs=1e-12)
        assert row["beta0"] == pytest.approx(state.beta0, abs=1e-12)
        reference = floquet(build_system(params, state), "dop853", tol=1e-11, rtol=1e-13,
                            atol=1e-13)  # fmt: skip
        assert row["max_real_exponent"] == pytest.approx(reference.max_real_exponent, abs=1e-9)


def test_option_rows_do_not_depend_on_batch_mates():
    # Baseline points batched with option points keep their own numbers.
    grid = _grid([{"p": 1.2, "omega_zeta": 0.8}, *OPTION_POINTS[:3], {"mu": 0.2}])
    items = list(enumerate(grid))
    whole = evaluate_items(items, "cheb", 1e-9, {}, False)
    alone = [evaluate_items([item], "cheb", 1e-9, {}, False)[0] for item in items]
    assert whole == alone


def _sweep(tmp_path: Path, text: str):
    case = tmp_path / "case.yaml"
    case.write_text(text)
    return runner.invoke(app, ["sweep", str(case), "--out", str(tmp_path / "out"), "-j", "1",
                               "-q"])  # fmt: skip


def test_ct_sigma_with_fixed_trim_is_exit_2_naming_both_keys(tmp_path):
    result = _sweep(tmp_path, "name: x\nparameters:\n  trim: fixed\n  theta0: 0.2\n"
                              "  ct_sigma: 0.1\n")  # fmt: skip
    assert result.exit_code == 2
    line = result.stderr.strip()
    assert "\n" not in line and "Traceback" not in result.output
    assert ":5: parameters.ct_sigma:" in line and "trim: fixed" in line
    result = _sweep(tmp_path, "name: x\nparameters:\n  theta1c: 0.1\n")
    assert result.exit_code == 2 and "parameters.theta1c" in result.stderr
    assert "trim: fixed" in result.stderr


def test_sweep_help_lists_every_parameter_key():
    result = runner.invoke(app, ["sweep", "--help"], terminal_width=200)
    text = " ".join(result.stdout.split())
    for key in PARAMETERS:
        assert key in text, key


def test_swept_option_gives_one_boundary_curve_per_value(tmp_path):
    result = _sweep(
        tmp_path,
        """\
name: kp
parameters:
  p: [1.0, 1.2, 1.4]
  omega_zeta: [0.9, 1.2, 1.5]
  mu: 0.0
  kp_zeta: [0.0, 0.2]
""",
    )
    assert result.exit_code == 0, result.output
    lines = (tmp_path / "out" / "boundary.csv").read_text().splitlines()
    header = lines[0].split(",")
    assert "kp_zeta" in header
    values = {line.split(",")[header.index("kp_zeta")] for line in lines[1:]}
    assert values == {"0.0", "0.2"}


def test_fixed_trim_sweep_reports_the_thrust_produced(tmp_path):
    result = _sweep(
        tmp_path,
        """\
name: fx
parameters:
  mu: 0.2
  trim: fixed
  theta0: [0.2, 0.25]
  theta1s: -0.05
""",
    )
    assert result.exit_code == 0, result.output
    lines = (tmp_path / "out" / "points.csv").read_text().splitlines()
    header = lines[0].split(",")
    rows = [dict(zip(header, line.split(","), strict=True)) for line in lines[1:]]
    thrust = [float(r["ct_sigma"]) for r in rows]
    assert thrust[1] > thrust[0] > 0  # more collective, more thrust
    for r in rows:
        want = trim(RotorParameters(mu=0.2, trim="fixed", theta0=float(r["theta0"]),
                                    theta1s=-0.05))  # fmt: skip
        assert math.isclose(float(r["ct_sigma"]), want.ct_sigma, abs_tol=1e-12)
        assert float(r["trim_residual"]) <= 1e-10
    # A resumed run accepts its own rows (ct_sigma is an output here).
    again = _sweep(tmp_path, (tmp_path / "case.yaml").read_text())
    assert again.exit_code == 0, again.output
    assert np.isfinite(thrust).all()


def test_compare_accepts_a_case_with_options(tmp_path):
    from rotorstab.sweep.compare import reference_exponent, rotor_from_case, rotor_system

    case = tmp_path / "c.yaml"
    case.write_text("name: c\nparameters:\n  blades: [1, 3]\n  hinge: lag-flap\n"
                    "  inertia: exact\n  trim: moment-periodic\n  kp_zeta: 0.1\n")  # fmt: skip
    rotor, blades, mus = rotor_from_case(case)
    assert (rotor.inertia, rotor.trim, rotor.kp_zeta, blades, mus) == (
        "exact",
        "moment-periodic",
        0.1,
        (1, 3),
        None,
    )
    system = rotor_system(rotor, 3, 0.4)
    assert system.fourier("mass").num_harmonics > 0  # the periodic mass of the MBC system
    # The reference (cheb-direct and DOP853 must agree) is established on it.
    ref = reference_exponent(system, 3, 0.4, digits=7)
    assert math.isfinite(ref.max_real_exponent) and ref.check < 1e-9
