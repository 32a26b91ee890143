"""PeriodicSystem and FourierSeries: evaluation, construction and refusal of bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rotorstab import FloquetInputError, FourierSeries, PeriodicSystem

TWO_PI = 2.0 * math.pi


def _random_series(rng: np.random.Generator, harmonics: int, n: int, period: float):
    cos = rng.normal(size=(harmonics + 1, n, n))
    sin = rng.normal(size=(harmonics + 1, n, n))
    sin[0] = 0.0
    return FourierSeries(cos=cos, sin=sin, period=period)


def test_series_evaluates_its_definition():
    # Independent value: the defining sum written out with math.cos/math.sin.
    rng = np.random.default_rng(1)
    s = _random_series(rng, 3, 2, 1.7)
    for t in rng.uniform(-3, 3, size=5):
        w = TWO_PI / 1.7
        expected = sum(
            s.cos[k] * math.cos(k * w * t) + s.sin[k] * math.sin(k * w * t) for k in range(4)
        )
        np.testing.assert_allclose(s(t), expected, rtol=0, atol=1e-13)
    assert s(np.array([0.1, 0.2])).shape == (2, 2, 2)


def test_from_samples_recovers_coefficients_exactly():
    rng = np.random.default_rng(2)
    s = _random_series(rng, 5, 3, TWO_PI)
    t = np.arange(16) * TWO_PI / 16
    back = FourierSeries.from_samples(s(t), TWO_PI).trimmed(1e-14)
    assert back.num_harmonics == 5
    np.testing.assert_allclose(back.cos, s.cos, atol=1e-13)
    np.testing.assert_allclose(back.sin, s.sin, atol=1e-13)


def test_derivative_matches_central_difference():
    rng = np.random.default_rng(3)
    s = _random_series(rng, 4, 2, 2.0)
    h = 1e-5
    for t in (0.3, 1.1):
        fd = (s(t + h) - s(t - h)) / (2 * h)
        np.testing.assert_allclose(s.derivative()(t), fd, atol=1e-7)


def test_repeats_is_gcd_of_harmonics():
    cos = np.zeros((7, 1, 1))
    cos[0], cos[3], cos[6] = 1.0, 0.5, 0.25
    s = FourierSeries(cos=cos, sin=np.zeros_like(cos), period=TWO_PI)
    assert s.repeats() == 3
    system = PeriodicSystem.from_fourier(TWO_PI, damping=s, stiffness=s)
    assert system.repeats == 3


def test_state_matrix_order_is_y_then_y_prime():
    M = np.array([[2.0, 0.0], [0.0, 4.0]])
    C = np.array([[1.0, 0.0], [0.0, 2.0]])
    K = np.array([[3.0, 1.0], [0.0, 8.0]])
    A = PeriodicSystem.from_second_order(M, C, K, 1.0).state_matrix(0.0)
    minv = np.linalg.inv(M)
    expected = np.block([[np.zeros((2, 2)), np.eye(2)], [-minv @ K, -minv @ C]])
    np.testing.assert_allclose(A, expected, atol=0)


def test_trace_integral_exact_and_by_quadrature_agree():
    # For a periodic mass matrix the quadrature path is used; for constant M the exact
    # mean; an independent value: scipy.integrate.quad of the trace.
    from scipy.integrate import quad

    def mass(t):
        return np.array([[1.0 + 0.3 * math.cos(t)]])

    def damping(t):
        return np.array([[0.2 + 0.1 * math.sin(2 * t)]])

    system = PeriodicSystem.from_second_order(mass, damping, [[1.0]], TWO_PI)
    expected = quad(lambda t: -damping(t)[0, 0] / mass(t)[0, 0], 0, TWO_PI, epsabs=1e-14)[0]
    assert system.trace_integral() == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (
            {"mass": np.eye(2), "damping": np.eye(3), "stiffness": np.eye(2), "period": 1.0},
            "one size",
        ),
        (
            {"mass": np.ones((2, 3)), "damping": np.eye(2), "stiffness": np.eye(2), "period": 1.0},
            "square",
        ),
        (
            {
                "mass": np.eye(2),
                "damping": [[np.nan, 0], [0, 1]],
                "stiffness": np.eye(2),
                "period": 1.0,
            },
            "non-finite",
        ),
        (
            {"mass": np.eye(1), "damping": np.eye(1), "stiffness": np.eye(1), "period": 0.0},
            "period",
        ),
        (
            {"mass": np.eye(1), "damping": np.eye(1), "stiffness": np.eye(1), "period": -1.0},
            "period",
        ),
        (
            {"mass": np.eye(1), "damping": np.eye(1), "stiffness": np.eye(1), "period": math.inf},
            "period",
        ),
        (
            {"mass": np.eye(1), "damping": np.eye(1), "stiffness": np.eye(1), "period": "x"},
            "period",
        ),
    ],
)
def test_bad_second_order_input_is_refused(kwargs, match):
    with pytest.raises(FloquetInputError, match=match):
        PeriodicSystem.from_second_order(**kwargs)


def test_singular_mass_is_reported_by_state_matrix():
    system = PeriodicSystem.from_second_order(np.zeros((1, 1)), [[1.0]], [[1.0]], 1.0)
    with pytest.raises(FloquetInputError, match="singular"):
        system.state_matrix(0.5)


def test_fourier_period_mismatch_is_refused():
    s = FourierSeries.constant(np.eye(1), 1.0)
    with pytest.raises(FloquetInputError, match="period"):
        PeriodicSystem.from_first_order(s, 2.0)


def test_conjugate_pairs_report_the_positive_frequency():
    # y'' + 0.2 y' + 1.3 y = 0: exponents -0.1 ± i sqrt(1.29); over T = 1 the
    # principal branch keeps them as they are (|imag| < pi). Both members of the pair
    # have the same real part; the reported critical frequency is the positive one.
    from rotorstab import METHODS, floquet

    system = PeriodicSystem.from_second_order(np.eye(1), [[0.2]], [[1.3]], 1.0)
    for method in METHODS:
        result = floquet(system, method, tol=1e-9)
        assert result.critical_frequency == pytest.approx(math.sqrt(1.29), abs=1e-7)
        assert result.exponents[0].imag > 0 > result.exponents[1].imag
