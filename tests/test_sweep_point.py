"""One grid point: statuses, failures that do not raise, health checks, no NaN."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

import rotorstab.model as model
from rotorstab.errors import ConvergenceError
from rotorstab.floquet import floquet
from rotorstab.sweep import point as point_module
from rotorstab.sweep.point import POINT_COLUMNS, evaluate_point, evaluate_point_full

HOVER = {
    "blades": 1, "p": 1.0, "omega_zeta": 1.1, "mu": 0.0, "gamma": 5.0, "ct_sigma": 0.2,
    "sigma": 0.05, "cd0": 0.01, "hinge": "flap-lag", "zeta_beta": 0.0, "zeta_zeta": 0.0,
}  # fmt: skip


def no_nan(row):
    return all(not (isinstance(v, float) and not math.isfinite(v)) for v in row.values())


def test_row_matches_a_direct_floquet_computation():
    pt = {**HOVER, "mu": 0.3, "index": 7}
    row, exponents = evaluate_point_full(pt, "dop853", 1e-9, {}, False)
    assert list(row) == POINT_COLUMNS and row["index"] == 7
    params = model.RotorParameters(**HOVER | {"mu": 0.3})
    trim_state = model.trim(params)
    direct = floquet(model.build_system(params, trim_state), "dop853", 1e-9)
    assert row["max_real_exponent"] == direct.max_real_exponent
    assert row["theta0"] == trim_state.theta0 and row["lambda"] == trim_state.inflow
    assert row["status"] == ("ok" if direct.stable else "unstable")
    assert row["work"].startswith("nfev=")
    assert len(exponents) == 4
    np.testing.assert_allclose([e[0] for e in exponents], direct.exponents.real)
    np.testing.assert_allclose([e[2] for e in exponents], np.abs(direct.multipliers))


def test_statuses_in_hover():
    # Kaza & Kvaternik 1979: flap-lag is unstable just above omega_zeta = 1 in hover, lag-flap not.
    unstable = evaluate_point(HOVER, "cheb", 1e-9, {}, False)
    stable = evaluate_point({**HOVER, "hinge": "lag-flap"}, "cheb", 1e-9, {}, False)
    assert unstable["status"] == "unstable" and unstable["stable"] is False
    assert unstable["max_real_exponent"] >= 0
    assert stable["status"] == "ok" and stable["stable"] is True
    assert stable["max_real_exponent"] < 0


def test_multiblade_has_the_single_blade_exponents_b_times():
    pt = {**HOVER, "blades": 3, "mu": 0.3, "omega_zeta": 1.4}
    _, single = evaluate_point_full(pt, "dop853", 1e-10, {}, False)
    _, full = evaluate_point_full(pt, "dop853", 1e-10, {}, True)
    assert len(single) == 4 and len(full) == 12
    np.testing.assert_allclose(
        sorted(e[0] for e in full), sorted(e[0] for e in single for _ in range(3)), atol=1e-8
    )


def test_trim_failure_is_a_failed_row_not_an_exception(monkeypatch):
    def no_trim(params, **kw):
        raise ConvergenceError("trim did not converge (test)")

    monkeypatch.setattr(model, "trim", no_trim)
    row, exponents = evaluate_point_full(HOVER, "cheb", 1e-9, {}, False)
    assert row["status"] == "failed" and "ConvergenceError" in row["reason"]
    assert row["stable"] is None and row["max_real_exponent"] is None and exponents == []
    assert no_nan(row)


def test_invalid_parameters_and_singular_systems_fail_softly(monkeypatch):
    row = evaluate_point({**HOVER, "mu": -1.0}, "cheb", 1e-9, {}, False)
    assert row["status"] == "failed" and "mu" in row["reason"]

    def singular(*args, **kw):
        raise np.linalg.LinAlgError("Singular matrix")

    monkeypatch.setattr(point_module, "floquet", singular)
    row = evaluate_point(HOVER, "cheb", 1e-9, {}, False)
    assert row["status"] == "failed" and "LinAlgError" in row["reason"]
    assert row["theta0"] is not None  # the trim before the failure is kept


def test_non_finite_result_is_failed(monkeypatch):
    real = point_module.floquet

    def nan_result(system, method, tol, **options):
        return dataclasses.replace(
            real(system, method, tol, **options), max_real_exponent=math.nan, liouville=math.inf
        )

    monkeypatch.setattr(point_module, "floquet", nan_result)
    row = evaluate_point(HOVER, "dop853", 1e-9, {}, False)
    assert row["status"] == "failed" and "non-finite" in row["reason"]
    assert no_nan(row)


def test_health_check_recomputes_tighter_then_marks_suspect(monkeypatch):
    real = point_module.floquet
    calls = []

    def bad_liouville(system, method, tol, **options):
        calls.append(tol)
        return dataclasses.replace(real(system, method, tol, **options), liouville=1e-3)

    monkeypatch.setattr(point_module, "floquet", bad_liouville)
    row = evaluate_point(HOVER, "dop853", 1e-8, {}, False)
    assert calls == [1e-8, 1e-10]
    assert row["status"] == "suspect" and "Liouville" in row["reason"]
    assert row["stable"] is False and row["max_real_exponent"] is not None


def test_health_check_cured_by_the_tighter_tolerance(monkeypatch):
    real = point_module.floquet

    def bad_at_loose_tol(system, method, tol, **options):
        result = real(system, method, tol, **options)
        return dataclasses.replace(result, liouville=1e-3) if tol > 1e-9 else result

    monkeypatch.setattr(point_module, "floquet", bad_at_loose_tol)
    row = evaluate_point({**HOVER, "hinge": "lag-flap"}, "dop853", 1e-8, {}, False)
    assert row["status"] == "ok" and row["reason"] is None
    assert row["liouville"] < 1e-6


def test_a_missed_convergence_estimate_is_suspect(monkeypatch):
    # A method whose own error estimate exceeds the requested tol, at tol and at
    # tol/100, must not give a plain verdict.
    real = point_module.floquet

    def unconverged(system, method, tol, **options):
        return dataclasses.replace(real(system, method, tol, **options), error_estimate=1e-3)

    monkeypatch.setattr(point_module, "floquet", unconverged)
    row = evaluate_point(HOVER, "cheb", 1e-8, {}, False)
    assert row["status"] == "suspect" and "error estimate" in row["reason"]


def test_trim_residual_above_limit_is_suspect(monkeypatch):
    real_trim = model.trim

    def sloppy(params, **kw):
        return dataclasses.replace(real_trim(params, **kw), residual=1e-6)

    monkeypatch.setattr(model, "trim", sloppy)
    row = evaluate_point(HOVER, "cheb", 1e-9, {}, False)
    assert row["status"] == "suspect" and "trim residual" in row["reason"]
    assert row["trim_residual"] == 1e-6


def test_a_folded_blade_trim_root_is_suspect_not_a_verdict():
    # Hover, very soft flap, high thrust: the trim converges to beta0 ~ 18.8 rad
    # (found by the extreme-input scan); the numbers are docs/model.md's but no rotor
    # equilibrium, so the row must not read as plainly stable or unstable.
    from rotorstab.model import RotorParameters, trim
    from rotorstab.sweep.batch import evaluate_items

    params = RotorParameters(p=0.2, ct_sigma=0.3, gamma=20.0, mu=0.0)
    assert abs(trim(params).beta0) > 3.0  # the independent fact behind the test
    point = params.as_dict()
    row, _ = evaluate_point_full({**point, "index": 0}, "cheb", 1e-8, {}, False)
    assert row["status"] == "suspect" and "beta0" in row["reason"]
    assert evaluate_items([(0, point)], "cheb", 1e-8, {}, False)[0]["row"] == row


def test_liouville_limit_follows_what_double_precision_allows():
    from rotorstab.sweep.point import LIOUVILLE_LIMIT, liouville_limit

    assert liouville_limit([1.0, 0.5j, -0.5j]) == LIOUVILLE_LIMIT
    # A multiplier 1e-7 of the largest is resolved, and det Φ good to ~64 eps / 1e-7.
    assert liouville_limit([1.0, 1e-7]) == max(
        LIOUVILLE_LIMIT, 64 * 2.220446049250313e-16 * 1.0000001e7
    )
    # Below √eps it is rounding noise: no check (stacked, as the batch path uses it).
    np.testing.assert_array_equal(
        liouville_limit(np.array([[1.0, 1e-9], [1.0, 0.9]])), [math.inf, LIOUVILLE_LIMIT]
    )


def test_a_heavily_damped_rotor_is_ok_not_suspect():
    # Structural damping of several times critical: multipliers e^-40 and below, whose
    # product det Φ no method resolves. The least-damped exponent is still exact.
    for method in ("cheb", "dop853"):
        params = {**HOVER, "mu": 0.4, "zeta_beta": 6.0, "zeta_zeta": 3.0}
        row = evaluate_point({**params, "index": 0}, method, 1e-9, {}, False)
        assert row["status"] == "ok", row["reason"]
        rotor = model.RotorParameters(**params)
        ref = floquet(
            model.build_system(rotor, model.trim(rotor)), "cheb", 1e-12, terms=60, subintervals=8
        )
        assert abs(row["max_real_exponent"] - ref.max_real_exponent) <= 1e-9
