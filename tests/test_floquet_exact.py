"""Systems whose Floquet transition matrix is known exactly, for every method.

Strongly decaying systems are where a method's error, relative to the solution along
the period rather than to its end value, shows: Φ(T) is far below 1 and only pieces of
the period over which the solution decays by a few e-folds keep it accurate
(estimates.pieces_for_decay). References are exact: ∫ of a scalar rate, a constant
equation multiplied through by a periodic mass, and a Lyapunov-Floquet transformation
x = P(t) z of z' = B z with P(0) = P(T) = I, for which Φ(T) = expm(T B).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from rotorstab.errors import ConvergenceError
from rotorstab.floquet import METHODS, FourierSeries, PeriodicSystem, floquet
from rotorstab.floquet.base import _liouville
from rotorstab.floquet.estimates import pieces_for_decay

TWO_PI = 2.0 * math.pi
CHEB = ["cheb", "cheb-ss", "cheb-direct"]
# averaged is an approximation (tests/test_averaged.py): no exact solution applies.
INTEGRATORS = [name for name in METHODS if name not in [*CHEB, "hill", "averaged"]]


def scalar_decay() -> PeriodicSystem:
    """x' = (−50 + cos t) x: Φ(2π) = exp(−100π) ≈ 4e-137, exponent exactly −50."""
    A = FourierSeries(cos=np.array([[[-50.0]], [[1.0]]]), sin=np.zeros((2, 1, 1)), period=TWO_PI)
    return PeriodicSystem.from_first_order(A, TWO_PI)


def massed_decay() -> tuple[PeriodicSystem, np.ndarray]:
    """(2 + sin t)(y'' + 100 y' + 2504 y) = 0: the constant equation's solutions."""
    m = FourierSeries(
        cos=np.array([[[2.0]], [[0.0]]]), sin=np.array([[[0.0]], [[1.0]]]), period=TWO_PI
    )
    system = PeriodicSystem.from_second_order(
        m,
        FourierSeries(cos=100.0 * m.cos, sin=100.0 * m.sin, period=TWO_PI),
        FourierSeries(cos=2504.0 * m.cos, sin=2504.0 * m.sin, period=TWO_PI),
        TWO_PI,
    )
    return system, np.array([-50.0, -50.0])  # −50 ± 2i (imaginary parts ≡ 0 mod 1)


def lyapunov_floquet() -> tuple[PeriodicSystem, np.ndarray]:
    """x = expm(S sin t) z, z' = B z: A(t) = S cos t + P(t) B P(t)⁻¹, Φ(2π) = expm(2π B)."""
    rng = np.random.default_rng(3)
    S = 0.4 * rng.standard_normal((3, 3))
    B = np.array([[-6.0, 2.0, 0.0], [-2.0, -6.0, 0.5], [0.0, 0.0, -9.0]])  # −6 ± 2i, −9

    def A(t):
        P = scipy.linalg.expm(S * math.sin(t))
        return S * math.cos(t) + P @ B @ np.linalg.inv(P)

    return PeriodicSystem.from_first_order(A, TWO_PI), np.array([-6.0, -6.0, -9.0])


def _real_parts(result) -> np.ndarray:
    return np.sort(result.exponents.real)[::-1]


@pytest.mark.parametrize("method", [*CHEB[:2], "hill"])
@pytest.mark.parametrize("tol", [1e-4, 1e-8])
def test_scalar_decay_chebyshev(method, tol):
    r = floquet(scalar_decay(), method, tol=tol)
    assert abs(r.max_real_exponent + 50.0) <= tol
    assert r.ftm[0, 0] == pytest.approx(math.exp(-100.0 * math.pi), rel=1e-6)
    assert r.error_estimate <= tol and r.liouville < 1e-8


@pytest.mark.parametrize("method", ["rk45", "radau"])
def test_scalar_decay_integrators(method):
    tol = 1e-4
    r = floquet(scalar_decay(), method, tol=tol)
    assert abs(r.max_real_exponent + 50.0) <= tol
    assert r.work["pieces"] > 1
    assert abs(r.max_real_exponent + 50.0) <= r.error_estimate + 1e-12


@pytest.mark.parametrize("method", [*CHEB, "dop853", "hill"])
def test_decay_with_periodic_mass(method):
    system, real = massed_decay()
    tol = 1e-4 if method == "dop853" else 1e-6
    r = floquet(system, method, tol=tol)
    assert np.max(np.abs(_real_parts(r) - real)) <= tol
    exact = scipy.linalg.expm(TWO_PI * np.array([[0.0, 1.0], [-2504.0, -100.0]]))
    assert np.linalg.norm(r.ftm - exact) <= 10 * tol * TWO_PI * np.linalg.norm(exact)


@pytest.mark.parametrize("method", ["cheb", "cheb-ss", "dop853", "radau", "lsoda"])
def test_lyapunov_floquet_transformed_system(method):
    system, real = lyapunov_floquet()
    tol = 1e-8 if method.startswith("cheb") else 1e-6
    r = floquet(system, method, tol=tol)
    assert np.max(np.abs(_real_parts(r) - real)) <= tol
    exact = scipy.linalg.expm(
        TWO_PI * np.array([[-6.0, 2.0, 0.0], [-2.0, -6.0, 0.5], [0, 0, -9.0]])
    )
    # Φ(2π) = expm(2πB), relative to its own size (≈ e^{-37.7}).
    assert np.linalg.norm(r.ftm - exact) <= 1e-5 * np.linalg.norm(exact)


def test_pieces_for_decay():
    assert pieces_for_decay(np.eye(3), 1) == 1
    assert pieces_for_decay(np.exp(-2.9) * np.eye(3), 1) == 1
    # 30 e-folds over one piece: at least 10 pieces of ≤ 3, aimed at half that.
    assert pieces_for_decay(np.exp(-30.0) * np.eye(2), 1) == 20
    assert pieces_for_decay(np.exp(-30.0) * np.eye(2), 20) == 20
    assert pieces_for_decay(np.zeros((2, 2)), 4) == 32  # underflowed: beyond measure


def test_liouville_check_never_overflows():
    assert _liouville(1.0, 0.0, 0.0) == 0.0
    assert _liouville(1.0, 1e-12, 0.0) == pytest.approx(1e-12, rel=1e-6)
    assert _liouville(1.0, 800.0, 0.0) == math.inf
    assert _liouville(1.0, -800.0, 0.0) == pytest.approx(1.0)
    assert _liouville(-1.0, 0.0, 0.0) == 2.0
    assert _liouville(0.0, -math.inf, 0.0) == math.inf


@pytest.mark.parametrize("method", ["cheb", "rk45", "dop853", "radau", "bdf", "lsoda", "hill"])
def test_an_unresolved_fast_mode_is_no_crash(method):
    # det Φ ≈ e^{-1256}: beyond float range, once an OverflowError in the check.
    cos = np.zeros((2, 2, 2))
    cos[0] = [[-200.0, 0.0], [0.0, 0.1]]
    cos[1] = [[0.0, 1.0], [1.0, 0.0]]
    system = PeriodicSystem.from_first_order(
        FourierSeries(cos=cos, sin=np.zeros_like(cos), period=TWO_PI), TWO_PI
    )
    ref = floquet(system, "cheb", tol=1e-10, terms=40, subintervals=60)
    r = floquet(system, method, tol=1e-6)
    assert abs(r.max_real_exponent - ref.max_real_exponent) <= 1e-6


@pytest.mark.parametrize(
    ("order", "q", "kind", "method", "tol"),
    [
        (1, 2.0, "b", "cheb-ss", 2.8e-7),
        (0, 5.0, "a", "cheb-ss", 1.7e-6),
        (2, 5.0, "a", "cheb", 9.8e-5),
        (4, 10.0, "b", "cheb", 9.9e-8),
        (1, 2.0, "b", "hill", 2.8e-7),
        (2, 5.0, "a", "hill", 2.8e-7),
    ],
)
def test_mathieu_transition_curve_real_parts(order, q, kind, method, tol):
    # On a transition curve Φ has a Jordan block at ±1: the real parts of the exponents
    # are 0 (to ~1e-8 for a rounded to double), and an error δ in Φ moves them by ~√δ.
    # These tolerances were once missed by up to 18x with a first-order estimate.
    import scipy.special

    a = (scipy.special.mathieu_a if kind == "a" else scipy.special.mathieu_b)(order, q)
    K = FourierSeries(cos=np.array([[[a]], [[-2.0 * q]]]), sin=np.zeros((2, 1, 1)), period=math.pi)
    system = PeriodicSystem.from_second_order(np.eye(1), np.zeros((1, 1)), K, math.pi)
    r = floquet(system, method, tol=tol)
    assert np.max(np.abs(r.exponents.real)) <= tol
    assert np.max(np.abs(r.exponents.real)) <= r.error_estimate + 1e-8


def tiny_phi_system(T: float) -> PeriodicSystem:
    """x' = ([[-50, 2], [-2, -50]] + cos(2πt/T)/2) x: exponents −50 ± 2i, Φ(10) ≈ 1e-217."""
    cos = np.zeros((2, 2, 2))
    cos[0] = [[-50.0, 2.0], [-2.0, -50.0]]
    cos[1] = 0.5 * np.eye(2)
    return PeriodicSystem.from_first_order(
        FourierSeries(cos=cos, sin=np.zeros_like(cos), period=T), T
    )


@pytest.mark.parametrize("method", ["cheb", "cheb-ss", "dop853", "hill"])
def test_a_transition_matrix_near_underflow(method):
    # ‖Φ‖ ≈ 1e-217: LAPACK's dgeev (scipy 1.17) gave |λ| ≈ 1e-139 for such a matrix,
    # numpy's norm underflowed to 0 and the Hölder bound √(‖Φ‖δ) to an estimate of 0.
    tol = 1e-6
    r = floquet(tiny_phi_system(10.0), method, tol=tol)
    err = np.max(np.abs(r.exponents.real + 50.0))
    assert err <= tol
    assert 0.0 < r.error_estimate and err <= r.error_estimate + 1e-12


def test_eigen_analysis_is_scale_free():
    from rotorstab.floquet.lapack import eig_condition, eigenvalues

    c, s = math.cos(20.0), math.sin(20.0)
    A = np.array([[c, -s], [s, c]])
    for scale in (1.0, math.exp(-500.0), math.exp(600.0)):
        lam, kappa = eig_condition(scale * A)
        np.testing.assert_allclose(np.abs(lam), scale, rtol=1e-14)
        np.testing.assert_allclose(kappa, 1.0, rtol=1e-12)
        np.testing.assert_allclose(np.abs(eigenvalues(scale * A)), scale, rtol=1e-14)


@pytest.mark.parametrize("method", CHEB[:2])
def test_coefficients_too_fast_for_chebyshev_are_refused_not_allocated(method):
    # ‖A‖ ~ 1e6 over 40 harmonics asks for thousands of terms: it tried to allocate
    # 15 GiB of tables (MemoryError, or the kernel's OOM killer) before saying anything.
    rng = np.random.default_rng(4)
    cos = np.zeros((41, 3, 3))
    cos[1:] = 1e6 * rng.standard_normal((40, 3, 3))
    A = FourierSeries(cos=cos, sin=np.zeros_like(cos), period=TWO_PI)
    with pytest.raises(ConvergenceError, match="vary too fast or are too large"):
        floquet(PeriodicSystem.from_first_order(A, TWO_PI), method, tol=1e-6)


def test_hill_on_a_decay_beyond_double_precision_says_so():
    # Φ underflows to zero (e^-800): hill divided by its norm (ZeroDivisionError).
    cos = np.array([[[-800.0 / TWO_PI]], [[1.0]]])
    A = FourierSeries(cos=cos, sin=np.zeros_like(cos), period=TWO_PI)
    with pytest.raises(ConvergenceError):
        floquet(PeriodicSystem.from_first_order(A, TWO_PI), "hill", tol=1e-8)
