"""Hill's method (harmonic balance) against exact Floquet solutions and the Chebyshev method.

Exact references: Mathieu transition curves (scipy.special.mathieu_a/b, where Φ(π) has
a double multiplier ±1), the damped Mathieu equation on such a curve (y = e^{-ct/2} u
turns it into the undamped one with a − c²/4, so every exponent has real part −c/2),
and a Lyapunov–Floquet transformation x = P(t) z of z' = B z by a rotation P(t)
(a trigonometric polynomial with P⁻¹ = Pᵀ and P(0) = P(2π) = I), for which
Φ(2π) = expm(2πB). Where no closed form exists (Mathieu points, x'' + (2.5 + 2 cos t) x
= 0, rotors) the reference is two independent methods agreeing far below tol.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
import scipy.special

from rotorstab.errors import FloquetInputError
from rotorstab.floquet import FourierSeries, PeriodicSystem, floquet
from rotorstab.model import RotorParameters, build_system, trim

TWO_PI = 2.0 * math.pi
TOL = 1e-10


def mathieu(a: float, q: float, c: float = 0.0) -> PeriodicSystem:
    """y'' + c y' + (a − 2q cos 2t) y = 0, period π."""
    K = FourierSeries(cos=np.array([[[a]], [[-2.0 * q]]]), sin=np.zeros((2, 1, 1)), period=math.pi)
    return PeriodicSystem.from_fourier(
        math.pi, damping=FourierSeries.constant([[c]], math.pi), stiffness=K
    )


def characteristic(kind: str, order: int, q: float) -> float:
    return (scipy.special.mathieu_a if kind == "a" else scipy.special.mathieu_b)(order, q)


CURVES = [("a", 0, 1.0), ("a", 1, 1.0), ("b", 1, 1.0), ("b", 2, 2.0), ("a", 2, 3.0), ("b", 4, 10.0)]


@pytest.mark.parametrize(("kind", "order", "q"), CURVES)
def test_mathieu_transition_curves(kind, order, q):
    # Double multiplier +1 (even order) or −1 (odd): trace Φ(π) = ±2, det Φ = 1, real
    # parts 0. Φ has a Jordan block there: the chosen eigenvectors are parallel and
    # the invariant subspace comes from the ordered Schur form.
    r = floquet(mathieu(characteristic(kind, order, q), q), "hill", tol=TOL)
    expected = 2.0 if order % 2 == 0 else -2.0
    assert abs(np.trace(r.ftm) - expected) <= TOL * np.linalg.norm(r.ftm)
    assert abs(np.linalg.det(r.ftm) - 1.0) <= 1e-12
    # An error δ in Φ splits a Jordan block by √δ: the real parts are 0 to ~1e-8, and
    # the estimate says so (it is not below tol here, honestly).
    assert np.max(np.abs(r.exponents.real)) <= 1e-7
    assert np.max(np.abs(r.exponents.real)) <= r.error_estimate + 1e-12
    assert r.liouville < 1e-10


@pytest.mark.parametrize(("kind", "order", "q"), CURVES[:4])
def test_damped_mathieu_on_a_transition_curve(kind, order, q):
    c = 0.3
    a = characteristic(kind, order, q) + c * c / 4.0
    r = floquet(mathieu(a, q, c), "hill", tol=TOL)
    # Φ = e^{−cπ/2} Φ_undamped: every real part is −c/2, the trace ±2 e^{−cπ/2}.
    np.testing.assert_allclose(r.exponents.real, -c / 2.0, atol=1e-7)
    expected = (2.0 if order % 2 == 0 else -2.0) * math.exp(-c * math.pi / 2.0)
    assert abs(np.trace(r.ftm) - expected) <= TOL * np.linalg.norm(r.ftm)


@pytest.fixture(scope="module")
def references():
    """(system, reference) pairs: Chebyshev at 1e-13 checked against DOP853 at rtol 1e-13."""
    K = FourierSeries(cos=np.array([[[2.5]], [[2.0]]]), sin=np.zeros((2, 1, 1)), period=TWO_PI)
    cases = {
        "mathieu-stable": mathieu(2.5, 0.8),
        "mathieu-unstable": mathieu(1.2, 1.0),
        "mathieu-damped": mathieu(4.5, 2.5, 0.2),
        "x''+(2.5+2cos t)x": PeriodicSystem.from_fourier(
            TWO_PI, damping=FourierSeries.constant([[0.0]], TWO_PI), stiffness=K
        ),
    }
    out = {}
    for name, system in cases.items():
        ref = floquet(system, "cheb", tol=1e-13)
        check = floquet(system, "dop853", tol=1e-11, rtol=1e-13, atol=1e-14)
        assert abs(ref.max_real_exponent - check.max_real_exponent) < 1e-11
        out[name] = (system, ref)
    return out


@pytest.mark.parametrize(
    "name", ["mathieu-stable", "mathieu-unstable", "mathieu-damped", "x''+(2.5+2cos t)x"]
)
@pytest.mark.parametrize("tol", [1e-4, 1e-7, TOL])
def test_points_meet_tol(references, name, tol):
    system, ref = references[name]
    r = floquet(system, "hill", tol=tol)
    err = np.max(np.abs(np.sort(r.exponents.real) - np.sort(ref.exponents.real)))
    assert err <= tol
    assert r.error_estimate <= tol
    assert np.max(np.abs(r.ftm - ref.ftm)) <= 10 * tol * system.period * np.linalg.norm(ref.ftm)
    np.testing.assert_allclose(r.multipliers, ref.multipliers, atol=10 * tol)
    assert r.liouville < 1e-9


def lyapunov_floquet_fourier() -> tuple[PeriodicSystem, np.ndarray]:
    """x = P(t) z, z' = B z, P(t) the rotation by t about a fixed axis: Φ(2π) = expm(2πB)."""
    u = np.array([1.0, 2.0, 2.0]) / 3.0
    S = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
    B = np.array([[-0.3, 2.0, 0.0], [-2.0, -0.3, 0.5], [0.0, 0.0, -0.9]])  # −0.3 ± 2i, −0.9

    def P(t):  # Rodrigues: a degree-1 trigonometric polynomial, orthogonal
        return np.eye(3) + math.sin(t) * S + (1.0 - math.cos(t)) * S @ S

    def A(t):  # P' Pᵀ + P B Pᵀ: degree 2
        dP = math.cos(t) * S + math.sin(t) * S @ S
        return dP @ P(t).T + P(t) @ B @ P(t).T

    samples = np.array([A(t) for t in np.arange(8) * TWO_PI / 8])
    series = FourierSeries.from_samples(samples, TWO_PI)
    return PeriodicSystem.from_first_order(series, TWO_PI), B


def test_lyapunov_floquet_transformed_system():
    system, B = lyapunov_floquet_fourier()
    r = floquet(system, "hill", tol=TOL)
    exact = scipy.linalg.expm(TWO_PI * B)
    assert np.max(np.abs(r.ftm - exact)) <= TOL * TWO_PI * np.linalg.norm(exact)
    np.testing.assert_allclose(
        np.sort(r.exponents.real), np.sort(np.linalg.eigvals(B).real), atol=TOL
    )
    assert r.liouville < 1e-10


def test_frequencies_are_the_physical_ones_not_aliases():
    # y'' + 0.1 y' + (25 + 0.5 cos t) y = 0: a mode near 5 per period. The principal
    # branch folds its frequency into (−1/2, 1/2]; Hill's centred copy keeps it.
    K = FourierSeries(cos=np.array([[[25.0]], [[0.5]]]), sin=np.zeros((2, 1, 1)), period=TWO_PI)
    system = PeriodicSystem.from_fourier(
        TWO_PI, damping=FourierSeries.constant([[0.1]], TWO_PI), stiffness=K
    )
    r = floquet(system, "hill", tol=TOL)
    assert r.frequencies is not None
    np.testing.assert_allclose(np.sort(np.abs(r.frequencies)), math.sqrt(25.0 - 0.0025), rtol=1e-3)
    # Same exponents modulo one harmonic (ω = 1 here).
    shift = r.frequencies - r.exponents.imag
    np.testing.assert_allclose(shift, np.round(shift), atol=1e-9)
    assert floquet(system, "cheb").frequencies is None


def test_periodic_mass_quadratic_form_agrees_with_a_tight_integrator():
    T = TWO_PI
    mc = np.zeros((2, 2, 2))
    ms = np.zeros((2, 2, 2))
    mc[0] = [[1.0, 0.1], [0.1, 0.8]]
    mc[1] = [[0.2, 0.05], [0.05, 0.1]]
    ms[1] = [[0.0, 0.1], [0.1, 0.05]]
    kc = np.zeros((3, 2, 2))
    ks = np.zeros((3, 2, 2))
    kc[0] = [[1.5, 0.2], [-0.1, 2.2]]
    kc[2] = [[0.3, 0.0], [0.1, 0.2]]
    ks[1] = [[0.2, 0.1], [0.0, 0.1]]
    C = FourierSeries.constant([[0.1, 0.0], [0.02, 0.15]], T)
    system = PeriodicSystem.from_fourier(
        T, mass=FourierSeries(mc, ms, T), damping=C, stiffness=FourierSeries(kc, ks, T)
    )
    ref = floquet(system, "dop853", tol=1e-11, rtol=1e-13, atol=1e-14)
    r = floquet(system, "hill", tol=TOL)
    assert np.max(np.abs(np.sort(r.exponents.real) - np.sort(ref.exponents.real))) <= 1e-9
    assert np.max(np.abs(r.ftm - ref.ftm)) <= 1e-9 * np.linalg.norm(ref.ftm)


def test_strong_decay_with_periodic_mass():
    # (2 + sin t)(y'' + 100 y' + 2504 y) = 0: exponents −50 ± 2i exactly; Φ ≈ 1e-137.
    m = FourierSeries(
        cos=np.array([[[2.0]], [[0.0]]]), sin=np.array([[[0.0]], [[1.0]]]), period=TWO_PI
    )
    system = PeriodicSystem.from_second_order(
        m,
        FourierSeries(cos=100.0 * m.cos, sin=100.0 * m.sin, period=TWO_PI),
        FourierSeries(cos=2504.0 * m.cos, sin=2504.0 * m.sin, period=TWO_PI),
        TWO_PI,
    )
    r = floquet(system, "hill", tol=1e-8)
    np.testing.assert_allclose(r.exponents.real, -50.0, atol=1e-8)
    # (Frequencies ±2 differ by a whole number of harmonics here, so the two solutions
    # are copies of one another's families and no frequency is distinguished.)
    exact = scipy.linalg.expm(TWO_PI * np.array([[0.0, 1.0], [-2504.0, -100.0]]))
    assert np.linalg.norm(r.ftm - exact) <= 1e-8 * np.linalg.norm(exact)


@pytest.fixture(scope="module", params=[1, 2, 3, 4, 5], ids=lambda b: f"b{b}")
def rotor(request):
    params = RotorParameters(blades=request.param, mu=0.35, p=1.12, omega_zeta=0.8)
    system = build_system(params, trim(params), full_mbc=True)
    return system, floquet(system, "cheb", tol=1e-13)


@pytest.mark.parametrize("tol", [1e-6, TOL])
def test_agrees_with_cheb_on_rotors(rotor, tol):
    system, ref = rotor
    r = floquet(system, "hill", tol=tol)
    err = np.max(np.abs(np.sort(r.exponents.real) - np.sort(ref.exponents.real)))
    assert err <= tol
    assert abs(r.max_real_exponent - ref.max_real_exponent) <= tol
    assert np.max(np.abs(r.ftm - ref.ftm)) <= tol * system.period * np.linalg.norm(ref.ftm)
    assert r.liouville <= max(1e-8, system.state_dim * system.period * tol)


def test_fixed_harmonics_estimate_bounds_the_actual_error(references):
    system, ref = references["mathieu-unstable"]
    for harmonics in (3, 4, 5, 6):
        r = floquet(system, "hill", tol=1e-6, harmonics=harmonics)
        assert r.work["harmonics"] == harmonics
        actual = np.max(np.abs(np.sort(r.exponents.real) - np.sort(ref.exponents.real)))
        assert actual <= r.error_estimate + 1e-13


def test_constant_system_is_expm():
    M = np.array([[2.0, 0.3], [0.3, 1.0]])
    C = np.array([[0.2, 0.05], [-0.1, 0.1]])
    K = np.array([[3.0, -0.5], [-0.4, 1.5]])
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(M, np.hstack([K, C]))]])
    r = floquet(PeriodicSystem.from_second_order(M, C, K, TWO_PI), "hill", tol=TOL)
    expected = scipy.linalg.expm(TWO_PI * A)
    assert np.max(np.abs(r.ftm - expected)) <= 1e-13 * np.linalg.norm(expected)
    np.testing.assert_allclose(np.sort(r.frequencies), np.sort(np.linalg.eigvals(A).imag))


def test_callable_systems_are_refused_clearly():
    system = PeriodicSystem.from_second_order(
        [[1.0]], [[0.0]], lambda t: [[2.5 + 2.0 * math.cos(t)]], TWO_PI
    )
    with pytest.raises(FloquetInputError, match="hill needs Fourier-series coefficients"):
        floquet(system, "hill")


def test_singular_mass_is_refused():
    mc = np.zeros((2, 2, 2))
    mc[0] = [[1.0, 0.0], [0.0, 0.0]]
    mc[1] = [[0.1, 0.0], [0.0, 0.0]]
    system = PeriodicSystem.from_second_order(
        FourierSeries(mc, np.zeros_like(mc), TWO_PI), 0.1 * np.eye(2), np.eye(2), TWO_PI
    )
    with pytest.raises(FloquetInputError, match="mass matrix is singular"):
        floquet(system, "hill")


@pytest.mark.parametrize("bad", [0, -3, 2.5, True, 10_000])
def test_bad_harmonics_are_refused(bad):
    with pytest.raises(FloquetInputError, match="harmonics must be"):
        floquet(mathieu(1.0, 1.0), "hill", harmonics=bad)


def test_multi_blade_modes_whose_copies_coincide():
    # b = 4: the multi-blade exponents repeat with frequencies whole harmonics apart, so
    # the Hill matrix has multiple eigenvalues whose eigenvectors LAPACK mixes across
    # copies; before they were unmixed, truncations N = 8 … 13 chose a dependent set.
    params = RotorParameters(blades=4, mu=0.5934, p=0.9507, omega_zeta=0.5403, hinge="lag-flap")
    system = build_system(params, trim(params), full_mbc=True)
    ref = floquet(system, "cheb", tol=1e-13)
    for harmonics in range(8, 14):
        r = floquet(system, "hill", tol=1e-8, harmonics=harmonics)
        err = np.max(np.abs(np.sort(r.exponents.real) - np.sort(ref.exponents.real)))
        assert err <= 1e-10
    r = floquet(system, "hill", tol=TOL)
    assert np.max(np.abs(r.ftm - ref.ftm)) <= TOL * system.period * np.linalg.norm(ref.ftm)
    # Conjugate pairs: the unambiguous frequencies come in ± pairs.
    np.testing.assert_allclose(np.sort(r.frequencies), -np.sort(r.frequencies)[::-1], atol=1e-9)
