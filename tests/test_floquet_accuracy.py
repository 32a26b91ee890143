"""Achieved accuracy of the exponents against tight references, in units of tol.

Each method must meet tol in every resolved real exponent for tol = 1e-4 … 1e-10,
without the caller choosing a resolution; the integrators start from their documented
tolerance rule (integrators.tolerances_for) and check it against a coarser run.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rotorstab.floquet import METHODS, FourierSeries, PeriodicSystem, floquet

TWO_PI = 2.0 * math.pi
TOLS = [1e-4, 1e-6, 1e-8, 1e-10]
CHEB = ["cheb", "cheb-ss", "cheb-direct"]
# hill is checked below on its own counters; averaged is an approximation with no tol.
INTEGRATORS = [name for name in METHODS if name not in [*CHEB, "hill", "averaged"]]


def mathieu(a: float, q: float) -> PeriodicSystem:
    K = FourierSeries(cos=np.array([[[a]], [[-2.0 * q]]]), sin=np.zeros((2, 1, 1)), period=math.pi)
    return PeriodicSystem.from_fourier(
        math.pi, damping=FourierSeries.constant([[0.05]], math.pi), stiffness=K
    )


def trig_system(n: int = 3, harmonics: int = 5, seed: int = 7) -> PeriodicSystem:
    """A damped multi-dof system whose damping and stiffness are trig polynomials."""
    rng = np.random.default_rng(seed)
    w = np.linspace(0.7, 2.5, n)

    def series(base, scale):
        c = np.zeros((harmonics + 1, n, n))
        s = np.zeros_like(c)
        c[0] = base
        for k in range(1, harmonics + 1):
            c[k] = scale * rng.standard_normal((n, n)) / k
            s[k] = scale * rng.standard_normal((n, n)) / k
        return FourierSeries(cos=c, sin=s, period=TWO_PI)

    K = series(np.diag(w**2) + 0.1 * rng.standard_normal((n, n)), 0.2)
    C = series(np.diag(0.1 * w), 0.02)
    return PeriodicSystem.from_fourier(TWO_PI, damping=C, stiffness=K)


CASES = {
    "mathieu-unstable": lambda: mathieu(1.2, 1.0),
    "mathieu-stable": lambda: mathieu(2.5, 0.8),
    "trig-3dof-h5": trig_system,
}


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request):
    """(system, reference result): Chebyshev with many terms, cross-checked by DOP853."""
    system = CASES[request.param]()
    ref = floquet(system, "cheb", tol=1e-12, terms=48, subintervals=6)
    # Independent value: DOP853 at rtol 1e-13 agrees with the reference to 1e-11.
    check = floquet(system, "dop853", tol=1e-11, rtol=1e-13, atol=1e-15)
    assert abs(check.max_real_exponent - ref.max_real_exponent) < 1e-11
    return request.param, system, ref


def _real_error(result, ref) -> float:
    return abs(result.max_real_exponent - ref.max_real_exponent)


@pytest.mark.parametrize("tol", TOLS)
@pytest.mark.parametrize("method", CHEB)
def test_chebyshev_meets_tol(case, method, tol):
    _, system, ref = case
    r = floquet(system, method, tol=tol)
    assert _real_error(r, ref) / tol <= 1.0
    # Every resolved exponent, not only the largest (sorted real parts).
    keep = np.abs(ref.multipliers) > 1e-6 * np.abs(ref.multipliers).max()
    err_all = np.max(np.abs(np.sort(r.exponents.real[keep]) - np.sort(ref.exponents.real[keep])))
    assert err_all / tol <= 1.0
    # The estimate is honest: the achieved error does not exceed it (beyond rounding).
    assert _real_error(r, ref) <= 10.0 * r.error_estimate + 1e-13
    assert r.work["terms"] > 0 and r.work["subintervals"] >= 1
    assert r.liouville < max(1e-8, 4 * system.state_dim * system.period * tol)


@pytest.mark.parametrize("tol", TOLS)
def test_hill_meets_tol(case, tol):
    _, system, ref = case
    r = floquet(system, "hill", tol=tol)
    keep = np.abs(ref.multipliers) > 1e-6 * np.abs(ref.multipliers).max()
    err_all = np.max(np.abs(np.sort(r.exponents.real[keep]) - np.sort(ref.exponents.real[keep])))
    assert err_all / tol <= 1.0
    assert err_all <= r.error_estimate + 1e-13
    assert r.error_estimate <= tol and r.work["harmonics"] > 0
    assert r.liouville < max(1e-8, 4 * system.state_dim * system.period * tol)


@pytest.mark.parametrize("tol", TOLS)
@pytest.mark.parametrize("method", INTEGRATORS)
def test_integrator_tolerance_rule_meets_tol(case, method, tol):
    _, system, ref = case
    r = floquet(system, method, tol=tol)
    assert _real_error(r, ref) / tol <= 1.0
    keep = np.abs(ref.multipliers) > 1e-6 * np.abs(ref.multipliers).max()
    err_all = np.max(np.abs(np.sort(r.exponents.real[keep]) - np.sort(ref.exponents.real[keep])))
    assert err_all / tol <= 1.0
    # The estimate (the change from a run 10x coarser) is honest and meets tol.
    assert err_all <= r.error_estimate + 1e-13
    assert r.error_estimate <= tol
    assert r.liouville < max(1e-8, 4 * system.state_dim * system.period * tol)


@pytest.mark.parametrize("method", ["rk45", "bdf"])
def test_integrator_with_fixed_tolerances_estimates_nothing(method):
    r = floquet(mathieu(2.5, 0.8), method, rtol=1e-8, atol=1e-10)
    assert math.isnan(r.error_estimate)
    assert r.work["pieces"] == 1


# --------------------------------------------------------------- random systems
_EPS = float(np.finfo(float).eps)


def random_system(seed: int, trial: int) -> PeriodicSystem:
    """Trial ``trial`` of a seeded stream of random trigonometric second-order systems.

    1-4 dof, harmonics 1-6 present with probability 0.6, periods π, 2π, 1 or 5, and
    amplitudes 0.1, 0.5 or 1.5 (the last are far from any small-parameter regime).
    """
    rng = np.random.default_rng(seed)
    for _ in range(trial + 1):
        n = int(rng.integers(1, 5))
        H = int(rng.integers(1, 7))
        period = float(rng.choice([math.pi, TWO_PI, 1.0, 5.0]))
        amp = float(rng.choice([0.1, 0.5, 1.5]))

        def series(base, n=n, H=H, period=period, amp=amp):
            cos = np.zeros((H + 1, n, n))
            sin = np.zeros_like(cos)
            cos[0] = base
            for k in range(1, H + 1):
                if rng.random() < 0.6:
                    cos[k] = amp * rng.normal(size=(n, n)) / k
                    sin[k] = amp * rng.normal(size=(n, n)) / k
            return FourierSeries(cos=cos, sin=sin, period=period)

        K0 = np.diag(rng.uniform(0.5, 4.0, n) ** 2)
        C0 = np.diag(rng.uniform(0.0, 0.5, n))
        system = PeriodicSystem.from_fourier(period, damping=series(C0), stiffness=series(K0))
    return system


def _resolved_real(result) -> np.ndarray:
    mod = np.abs(result.multipliers)
    return np.sort(result.exponents.real[mod >= math.sqrt(_EPS) * mod.max()])


def _random_case_error(seed: int, trial: int, tol: float) -> float:
    system = random_system(seed, trial)
    # Independent value: DOP853 at rtol 1e-13, checked against Radau at rtol 1e-13.
    ref = floquet(system, "dop853", tol=1e-12, rtol=1e-13, atol=1e-13)
    check = floquet(system, "radau", tol=1e-12, rtol=1e-13, atol=1e-13)
    a, b = _resolved_real(ref), _resolved_real(check)
    if a.shape != b.shape or np.max(np.abs(a - b)) > 0.1 * tol:
        pytest.skip("the two references do not agree to tol/10")
    got = _resolved_real(floquet(system, "cheb", tol=tol))
    assert got.shape == a.shape
    return float(np.max(np.abs(got - a)))


@pytest.mark.parametrize(
    ("seed", "trial", "tol"),
    [
        # Each failed once (the error above tol): a stagnation read as the rounding
        # floor (1, 17), two coarse solutions agreeing by chance (3, 37) and (5, 24),
        # and a geometric-decay credit without its 1/(1 − ρ) (6, 14).
        (1, 17, 1e-8),
        (3, 37, 1e-4),
        (5, 24, 1e-4),
        (6, 14, 1e-6),
    ],
)
def test_cheb_meets_tol_on_random_systems_that_once_failed(seed, trial, tol):
    assert _random_case_error(seed, trial, tol) <= tol


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 2])
@pytest.mark.parametrize("trial", range(0, 40, 3))
def test_cheb_meets_tol_on_random_systems(seed, trial):
    for tol in TOLS:
        assert _random_case_error(seed, trial, tol) <= tol


@pytest.mark.parametrize(("seed", "trial"), [(0, 16), (0, 28), (2, 4)])
def test_hill_meets_tol_on_random_systems_that_once_failed(seed, trial):
    # Each once stopped with an infinite estimate and errors up to 3e-5: two hopeless
    # coarse truncations in a row (change inf) were read as a stalled rounding floor.
    system = random_system(seed, trial)
    ref = floquet(system, "dop853", tol=1e-12, rtol=1e-13, atol=1e-13)
    for tol in (1e-6, 1e-10):
        r = floquet(system, "hill", tol=tol)
        assert np.max(np.abs(_resolved_real(r) - _resolved_real(ref))) <= tol
        assert r.error_estimate <= tol
