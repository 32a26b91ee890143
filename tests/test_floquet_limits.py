"""Where double precision or a method's work runs out: a clear error, never a silent number.

Every expected value here is exact: scalar systems x' = a(t) x have
Φ = exp(∫₀ᵀ a dt), and y'' + ω² y = 0 has Φ = rotation by ωT.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rotorstab import PeriodicSystem, floquet
from rotorstab.errors import ConvergenceError, FloquetInputError
from rotorstab.floquet import METHODS, FloquetMethod, FourierSeries, integrators

T = 2.0 * math.pi


@pytest.mark.parametrize(
    "system",
    [
        # e^{-1000}: Φ is below the smallest double (the old result: -0.074, estimate 0).
        PeriodicSystem.from_first_order(lambda t: [[-0.1]], 1e4),
        PeriodicSystem.from_first_order([[-1000.0]], T),
        PeriodicSystem.from_second_order([[1.0]], [[0.2]], [[1.0]], 1e12),
    ],
    ids=["callable decay e^-1000", "constant decay e^-6283", "damped oscillator over 1e12"],
)
def test_phi_beyond_double_precision_is_an_error_not_an_exponent(system):
    with pytest.raises(ConvergenceError, match="beyond what double precision holds"):
        floquet(system, "cheb")


def test_a_constant_system_whose_expm_overflows_is_an_error():
    with pytest.raises(ConvergenceError, match="overflows"):
        floquet(PeriodicSystem.from_first_order([[1e300]], T), "cheb")


def test_decay_just_inside_the_range_is_still_exact():
    # e^{-600}: representable, so the pieces keep it exact.
    system = PeriodicSystem.from_first_order(lambda t: [[-0.1]], 6000.0)
    result = floquet(system, "cheb", tol=1e-10)
    assert abs(result.max_real_exponent + 0.1) <= 1e-10


def test_the_estimate_does_not_claim_digits_that_rounding_destroyed():
    # x' = (-0.1 + 50 cos t) x: Φ = e^{-0.1 T} exactly, but the solution passes through
    # e^{50} on the way, so every method loses all digits to rounding. The estimate
    # must say so (it said 0.78 with an error of 2.8).
    series = FourierSeries(cos=np.array([[[-0.1]], [[50.0]]]), sin=np.zeros((2, 1, 1)), period=T)
    result = floquet(PeriodicSystem.from_first_order(series, T), "cheb", tol=1e-8)
    error = abs(result.max_real_exponent + 0.1)
    assert result.error_estimate >= error


def test_cheb_direct_with_a_singular_constant_mass_speaks_for_itself():
    system = PeriodicSystem.from_second_order([[1.0, 0.0], [0.0, 0.0]], np.eye(2), np.eye(2), T)
    with pytest.raises(FloquetInputError) as info:
        floquet(system, "cheb-direct")
    assert "cheb-direct does not" not in str(info.value)
    assert "singular" in str(info.value)


@pytest.mark.parametrize("method", sorted(METHODS))
def test_multipliers_are_complex_and_a_minus_one_pair_is_on_the_documented_branch(method):
    # y'' + y/4 = 0 over 2π: Φ = rotation by π, multipliers -1, -1 (real).
    system = PeriodicSystem.from_second_order([[1.0]], [[0.0]], [[0.25]], T)
    result = floquet(system, method, tol=1e-8)
    assert result.multipliers.dtype == np.complex128
    np.testing.assert_allclose(result.multipliers, [-1.0, -1.0], atol=1e-6)
    # Imaginary parts in (-1/2, 1/2] per rev: a pair split by the method's error is
    # ±(1/2 - δ); an unsplit one (Chebyshev: -1 ± 1e-16 i) is +1/2 twice, never -1/2.
    imag = result.exponents.imag
    assert np.all(imag > -0.5) and np.all(imag <= 0.5)
    assert imag.max() == pytest.approx(0.5, abs=1e-6)
    if method.startswith("cheb"):
        np.testing.assert_allclose(imag, [0.5, 0.5], atol=1e-12)


def test_an_integrator_that_would_run_for_hours_stops_with_a_clear_error(monkeypatch):
    # 1e6 / 2π oscillations per period; at the real limit this takes ~6 s, here less.
    monkeypatch.setattr(integrators, "MAX_NFEV", 20_000)
    system = PeriodicSystem.from_second_order(np.eye(1), [[0.2]], [[1.0]], 1e5)
    with pytest.raises(ConvergenceError, match="right-hand-side evaluations"):
        floquet(system, "rk45")


def test_numpy_float_tolerances_are_accepted():
    system = PeriodicSystem.from_second_order(np.eye(1), [[0.2]], [[1.0]], T)
    result = floquet(system, "rk45", rtol=np.float32(1e-9), atol=np.float64(1e-9))
    assert abs(result.max_real_exponent + 0.1) < 1e-6


def test_the_abstract_base_class_is_refused_as_a_method():
    system = PeriodicSystem.from_second_order(np.eye(1), [[0.2]], [[1.0]], T)
    with pytest.raises(FloquetInputError, match="abstract"):
        floquet(system, FloquetMethod)


@pytest.mark.parametrize("tol", ["1e-8", True, b"1e-8"])
def test_tol_must_be_a_number_not_a_string_or_a_bool(tol):
    system = PeriodicSystem.from_second_order(np.eye(1), [[0.2]], [[1.0]], T)
    with pytest.raises(FloquetInputError, match="tol must be a number"):
        floquet(system, tol=tol)


@pytest.mark.parametrize("method", ["rk45", "radau"])
def test_a_mass_that_vanishes_at_a_sample_is_singular_whatever_its_own_condition(method):
    # M(t) = cos²t is a perfectly conditioned 1 × 1 matrix of 4e-33 at t = π/2 (rk45
    # used to accept it and then integrate for ever towards the singularity).
    system = PeriodicSystem.from_second_order(lambda t: [[np.cos(t) ** 2]], [[0.1]], [[1.0]], T)
    with pytest.raises(FloquetInputError, match="singular"):
        floquet(system, method)


def test_cheb_direct_reports_a_singular_constant_mass_without_a_warning():
    system = PeriodicSystem.from_second_order([[1.0, 0.0], [0.0, 0.0]], np.eye(2), np.eye(2), T)
    with pytest.raises(FloquetInputError, match="singular"):
        floquet(system, "cheb-direct", expm_constant=False)
