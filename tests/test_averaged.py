"""The constant-coefficient approximation (`averaged`) on its own terms.

It is no Floquet solver, so it is not held to the exact-solution tests of the other
methods: it must equal the eigenvalues of the averaged matrices (computed here
independently, by sampling the coefficients), say that it is an approximation, and
equal the Floquet result exactly when the system is constant (a rotor in hover).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.special

from rotorstab.errors import FloquetInputError
from rotorstab.floquet import APPROXIMATE_METHODS, FourierSeries, PeriodicSystem, floquet
from rotorstab.model import RotorParameters, build_system, trim

TWO_PI = 2.0 * math.pi


def _series(rng, base, harmonics, scale, period):
    n = base.shape[0]
    cos = np.zeros((harmonics + 1, n, n))
    sin = np.zeros_like(cos)
    cos[0] = base
    cos[1:] = scale * rng.standard_normal((harmonics, n, n))
    sin[1:] = scale * rng.standard_normal((harmonics, n, n))
    return FourierSeries(cos=cos, sin=sin, period=period)


def _companion_eigenvalues(M, C, K):
    n = M.shape[0]
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:] = -np.linalg.solve(M, np.hstack([K, C]))
    return np.linalg.eigvals(A)


def _sorted(values):
    """By real part (to 1e-11, so that rounding does not order a pair), then imaginary."""
    return values[np.lexsort((values.imag, np.round(values.real, 11)))]


def test_second_order_equals_the_eigenvalues_of_the_averaged_matrices():
    rng = np.random.default_rng(11)
    period = 1.7
    M = _series(rng, np.diag([1.0, 1.5, 0.8]), 2, 0.1, period)
    C = _series(rng, np.diag([0.1, 0.2, 0.05]), 3, 0.05, period)
    K = _series(rng, np.diag([4.0, 9.0, 30.0]), 3, 0.5, period)
    system = PeriodicSystem.from_fourier(period, mass=M, damping=C, stiffness=K)
    r = floquet(system, "averaged")
    # Independent: the means by sampling the coefficients over one period (exact for
    # trigonometric polynomials of degree below the number of samples).
    t = np.arange(64) * period / 64
    expected = _companion_eigenvalues(
        system.mass(t).mean(0), system.damping(t).mean(0), system.stiffness(t).mean(0)
    )
    got = r.exponents.real + 1j * r.frequencies
    np.testing.assert_allclose(_sorted(got), _sorted(expected), rtol=0, atol=1e-12)
    # The frequencies exceed π/T: only the principal-branch exponents are folded.
    assert np.max(np.abs(r.frequencies)) > math.pi / period
    assert np.all(np.abs(r.exponents.imag) <= math.pi / period + 1e-12)
    assert r.approximate and math.isnan(r.error_estimate)
    # Liouville compares det Φ with the periodic system's ∫ tr A, which the average of a
    # periodic mass does not keep (tr M̄⁻¹C̄ ≠ mean of tr M⁻¹C): a measure of the model.
    assert r.liouville > 1e-6


def test_first_order_and_callable_coefficients():
    rng = np.random.default_rng(5)
    A = _series(rng, np.array([[-0.2, 1.0], [-3.0, -0.1]]), 2, 0.4, TWO_PI)
    fourier = floquet(PeriodicSystem.from_first_order(A, TWO_PI), "averaged")
    callable_ = floquet(PeriodicSystem.from_first_order(A.__call__, TWO_PI), "averaged")
    expected = np.linalg.eigvals(A(np.arange(16) * TWO_PI / 16).mean(0))
    for r in (fourier, callable_):
        got = r.exponents.real + 1j * r.frequencies
        np.testing.assert_allclose(_sorted(got), _sorted(expected), atol=1e-12)
        assert r.approximate


def test_averaging_misses_a_parametric_instability():
    # Mathieu a = 1, q = 0.3 lies inside the first instability tongue (between b₁ and
    # a₁); the average y'' + a y = 0 is neutrally stable, exponents ±i√a exactly.
    a, q = 1.0, 0.3
    assert scipy.special.mathieu_b(1, q) < a < scipy.special.mathieu_a(1, q)
    K = FourierSeries(cos=np.array([[[a]], [[-2.0 * q]]]), sin=np.zeros((2, 1, 1)), period=math.pi)
    system = PeriodicSystem.from_fourier(math.pi, damping=np.zeros((1, 1)), stiffness=K)
    assert floquet(system, "cheb").max_real_exponent > 0.1
    r = floquet(system, "averaged")
    np.testing.assert_allclose(r.exponents.real, 0.0, atol=1e-14)
    np.testing.assert_allclose(np.sort(r.frequencies), [-1.0, 1.0], atol=1e-14)


@pytest.mark.parametrize("blades", [3, 4])
def test_hover_equals_the_floquet_result_exactly(blades):
    params = RotorParameters(blades=blades, mu=0.0)
    system = build_system(params, trim(params), full_mbc=True)
    assert system.is_constant
    cheb = floquet(system, "cheb", tol=1e-12)
    r = floquet(system, "averaged")
    assert np.array_equal(r.ftm, cheb.ftm)  # one expm of one matrix
    # Repeated pairs (identical blades) are ordered by rounding: compare as multisets.
    np.testing.assert_allclose(_sorted(r.exponents), _sorted(cheb.exponents), rtol=0, atol=1e-12)
    assert r.max_real_exponent == pytest.approx(cheb.max_real_exponent, abs=1e-13)


def test_forward_flight_differs_from_floquet_and_is_flagged():
    params = RotorParameters(blades=4, mu=0.4)
    system = build_system(params, trim(params), full_mbc=True)
    r = floquet(system, "averaged")
    ref = floquet(system, "cheb", tol=1e-10)
    assert r.approximate and not ref.approximate
    assert abs(r.max_real_exponent - ref.max_real_exponent) > 1e-6
    assert "averaged" in APPROXIMATE_METHODS


def test_singular_averaged_mass_is_refused():
    system = PeriodicSystem.from_second_order(
        [[1.0, 0.0], [0.0, 0.0]], 0.1 * np.eye(2), np.eye(2), TWO_PI
    )
    with pytest.raises(FloquetInputError, match=r"averaged.*singular"):
        floquet(system, "averaged")


def test_no_options():
    with pytest.raises(FloquetInputError, match="valid options: none"):
        floquet(PeriodicSystem.from_first_order(np.eye(1), 1.0), "averaged", terms=3)
