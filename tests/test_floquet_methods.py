"""Every Floquet method on problems with known answers, and refusal of bad input.

Methods are parametrised over the registry ``METHODS`` (integrators with both the
single-pass and the N-pass scheme); errors are measured in units of tol.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
import scipy.special

from rotorstab.errors import FloquetInputError
from rotorstab.floquet import METHODS, FourierSeries, PeriodicSystem, floquet

TWO_PI = 2.0 * math.pi
CHEB = ["cheb", "cheb-ss", "cheb-direct"]
#: Hill's method (Fourier systems only; tests/test_hill.py) and the constant-coefficient
#: approximation, which is no Floquet solver and is tested on its own properties in
#: tests/test_averaged.py, not against exact Floquet solutions.
OTHERS = ["hill", "averaged"]
INTEGRATORS = [name for name in METHODS if name not in CHEB + OTHERS]
#: Methods whose Φ of a constant system is expm(T A) itself.
EXPM = [*CHEB, "hill"]
#: (method, options) for every Floquet method, integrators in both pass schemes.
ALL = [(name, {}) for name in [*CHEB, "hill"]] + [
    (name, {"passes": passes}) for name in INTEGRATORS for passes in ("single", "n")
]
ALL_IDS = [f"{m}-{o.get('passes', '')}".rstrip("-") for m, o in ALL]


def mathieu(a: float, q: float) -> PeriodicSystem:
    """y'' + (a − 2q cos 2t) y = 0, period π, as a Fourier system (ω = 2)."""
    K = FourierSeries(cos=np.array([[[a]], [[-2.0 * q]]]), sin=np.zeros((2, 1, 1)), period=math.pi)
    return PeriodicSystem.from_fourier(
        math.pi, damping=FourierSeries.constant([[0.0]], math.pi), stiffness=K
    )


def test_every_registered_method_is_covered():
    assert set(CHEB) | set(INTEGRATORS) | set(OTHERS) == set(METHODS)


# ------------------------------------------------------------ Mathieu transition curves
# scipy.special.mathieu_a(m, q) / mathieu_b(m, q) are the characteristic values of
# y'' + (a − 2q cos 2x) y = 0 whose solutions ce_m / se_m have period π (m even) or 2π
# (m odd): on these curves the multipliers over π are a double +1 (m even) or −1
# (m odd), so trace Φ(π) = ±2 (Abramowitz & Stegun 20.3; Φ has unit determinant).
CURVES = [("a", 0, 1.0), ("a", 1, 1.0), ("b", 1, 1.0), ("b", 2, 2.0), ("a", 2, 3.0)]


@pytest.mark.parametrize(("method", "options"), ALL, ids=ALL_IDS)
@pytest.mark.parametrize(("kind", "order", "q"), CURVES)
def test_mathieu_transition_curves_trace(method, options, kind, order, q):
    tol = 1e-8
    a = (scipy.special.mathieu_a if kind == "a" else scipy.special.mathieu_b)(order, q)
    r = floquet(mathieu(a, q), method, tol=tol, **options)
    expected = 2.0 if order % 2 == 0 else -2.0
    # Trace error in units of tol relative to ‖Φ‖: what an accuracy tol in the exponents
    # (δν ≈ δΦ / (|λ| T)) allows for a well-conditioned Φ.
    err = abs(np.trace(r.ftm) - expected) / (tol * np.linalg.norm(r.ftm))
    assert err <= 1.0
    assert r.liouville < 1e-8


# ------------------------------------------------------------ constant coefficients
def _constant_second_order():
    M = np.array([[2.0, 0.3], [0.3, 1.0]])
    C = np.array([[0.2, 0.05], [-0.1, 0.1]])
    K = np.array([[3.0, -0.5], [-0.4, 1.5]])
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(M, np.hstack([K, C]))]])
    return PeriodicSystem.from_second_order(M, C, K, TWO_PI), A


@pytest.mark.parametrize(("method", "options"), ALL, ids=ALL_IDS)
def test_constant_second_order_with_mass_is_expm(method, options):
    # Independent value: scipy.linalg.expm(T A), A the companion matrix with M⁻¹.
    system, A = _constant_second_order()
    tol = 1e-9
    r = floquet(system, method, tol=tol, **options)
    expected = scipy.linalg.expm(TWO_PI * A)
    # Chebyshev: the expm short cut; integrators: Φ to tol in exponent units (δΦ/(‖Φ‖T)).
    scale = 1e-13 if method in EXPM else tol * TWO_PI
    assert np.max(np.abs(r.ftm - expected)) <= scale * np.linalg.norm(expected)


@pytest.mark.parametrize(("method", "options"), ALL, ids=ALL_IDS)
def test_constant_first_order_is_expm(method, options):
    # Independent value: scipy.linalg.expm(T A).
    A = np.array([[-0.1, 1.0, 0.0], [-2.0, -0.05, 0.3], [0.0, 0.2, -0.4]])
    if method == "cheb-direct":
        with pytest.raises(FloquetInputError, match="second-order"):
            floquet(PeriodicSystem.from_first_order(A, TWO_PI), method)
        return
    r = floquet(PeriodicSystem.from_first_order(A, TWO_PI), method, tol=1e-9, **options)
    expected = scipy.linalg.expm(TWO_PI * A)
    scale = 1e-13 if method in EXPM else 1e-9 * TWO_PI
    assert np.max(np.abs(r.ftm - expected)) <= scale * np.linalg.norm(expected)


@pytest.mark.parametrize("method", ["cheb-ss", "cheb-direct"])
def test_constant_system_through_the_expansion(method):
    # With the expm short cut disabled the Chebyshev machinery itself must reproduce
    # scipy.linalg.expm(T A) to the requested tol.
    system, A = _constant_second_order()
    tol = 1e-10
    r = floquet(system, method, tol=tol, expm_constant=False)
    assert r.work["terms"] > 0
    expected = scipy.linalg.expm(TWO_PI * A)
    assert np.max(np.abs(r.ftm - expected)) <= tol * TWO_PI * np.linalg.norm(expected)


def test_constant_short_cut_reports_no_terms():
    system, _ = _constant_second_order()
    assert floquet(system, "cheb").work == {"terms": 0, "subintervals": 1}


# ------------------------------------------------------------ periodic mass matrix
def _periodic_mass_system():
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
    return PeriodicSystem.from_fourier(
        T, mass=FourierSeries(mc, ms, T), damping=C, stiffness=FourierSeries(kc, ks, T)
    )


def test_periodic_mass_direct_agrees_with_tight_integrator(monkeypatch):
    system = _periodic_mass_system()
    # Independent value: DOP853 at rtol 1e-13 on the inverted state-space form.
    ref = floquet(system, "dop853", tol=1e-11, rtol=1e-13, atol=1e-14)
    for tol in (1e-6, 1e-10):
        r = floquet(system, "cheb-direct", tol=tol)
        assert abs(r.max_real_exponent - ref.max_real_exponent) <= tol
        assert np.max(np.abs(r.ftm - ref.ftm)) <= tol * TWO_PI * np.linalg.norm(ref.ftm)
        # log det Φ = T Σ Re s_i, so its error is at most N T tol.
        assert r.liouville < max(1e-8, 4 * TWO_PI * tol)

    # The expansion itself never forms M(t)⁻¹ K or M(t)⁻¹ C (the Liouville check in
    # analyse does, which is why only the method's transition is run here).
    def no_inverse(self, t):
        raise AssertionError("cheb-direct must not need M(t)⁻¹ inside its expansion")

    monkeypatch.setattr(PeriodicSystem, "state_matrix", no_inverse)
    monkeypatch.setattr(PeriodicSystem, "state_fourier", no_inverse)
    transition = METHODS["cheb-direct"]().transition(system, TWO_PI, 1e-10)
    assert np.max(np.abs(transition.phi - ref.ftm)) <= 1e-10 * TWO_PI * np.linalg.norm(ref.ftm)


def test_periodic_mass_state_space_agrees_with_integrator():
    system = _periodic_mass_system()
    ref = floquet(system, "dop853", tol=1e-11, rtol=1e-13, atol=1e-14)
    r = floquet(system, "cheb-ss", tol=1e-9)
    assert abs(r.max_real_exponent - ref.max_real_exponent) <= 1e-9
    assert r.liouville < 1e-8


def _singular_mass_system(periodic: bool):
    T = TWO_PI
    if periodic:
        mc = np.zeros((2, 2, 2))
        mc[0] = [[1.0, 0.0], [0.0, 0.0]]
        mc[1] = [[0.1, 0.0], [0.0, 0.0]]
        M = FourierSeries(mc, np.zeros_like(mc), T)
    else:
        M = np.array([[1.0, 0.0], [0.0, 0.0]])
    return PeriodicSystem.from_second_order(M, np.eye(2) * 0.1, np.eye(2), T)


@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("method", ["cheb-ss", *INTEGRATORS])
def test_singular_mass_is_refused(method, periodic):
    with pytest.raises(FloquetInputError, match="mass matrix is singular"):
        floquet(_singular_mass_system(periodic), method, tol=1e-6)


def test_singular_mass_direct_is_refused():
    with pytest.raises(FloquetInputError, match="mass matrix is singular"):
        floquet(_singular_mass_system(True), "cheb-direct", tol=1e-6)


# ------------------------------------------------------------ callables and repeats
def test_callable_coefficients_match_fourier_ones():
    # Same Mathieu system given as callables: the generic interpolation path must agree
    # with the exact Bessel expansion.
    a, q = 2.5, 1.5
    fourier = floquet(mathieu(a, q), "cheb", tol=1e-10)

    def K(t):
        return np.array([[a - 2 * q * math.cos(2 * t)]])

    callable_sys = PeriodicSystem.from_second_order([[1.0]], [[0.0]], K, math.pi)
    for method in CHEB:
        r = floquet(callable_sys, method, tol=1e-10)
        assert abs(r.max_real_exponent - fourier.max_real_exponent) <= 1e-10
        assert np.max(np.abs(r.ftm - fourier.ftm)) <= 1e-8


def test_repeats_integrates_a_sub_period():
    # Mathieu over 2π is the π map squared (repeats = 2 detected from harmonic 2).
    a, q = 2.5, 1.5
    K = FourierSeries(
        cos=np.array([[[a]], [[0.0]], [[-2 * q]]]), sin=np.zeros((3, 1, 1)), period=TWO_PI
    )
    system = PeriodicSystem.from_fourier(
        TWO_PI, damping=FourierSeries.constant([[0.0]], TWO_PI), stiffness=K
    )
    assert system.repeats == 2
    r = floquet(system, "cheb", tol=1e-10)
    half = floquet(mathieu(a, q), "cheb", tol=1e-10)
    np.testing.assert_allclose(r.ftm, half.ftm @ half.ftm, atol=1e-9)


@pytest.mark.parametrize("method", CHEB)
def test_options_fix_the_resolution(method):
    system = mathieu(2.5, 1.5)
    r = floquet(system, method, tol=1e-8, terms=30, subintervals=2)
    assert r.work == {"terms": 30, "subintervals": 2}
    ref = floquet(system, "dop853", tol=1e-11, rtol=1e-13, atol=1e-14)
    assert abs(r.max_real_exponent - ref.max_real_exponent) <= 1e-8


# ------------------------------------------------------------ bad input
def test_unknown_method_lists_valid_names():
    with pytest.raises(FloquetInputError, match="valid methods: cheb, cheb-ss"):
        floquet(mathieu(1.0, 1.0), "chebyshev")


@pytest.mark.parametrize("method", CHEB)
def test_unknown_option_is_refused(method):
    with pytest.raises(
        FloquetInputError, match="valid options: expm_constant, subintervals, terms"
    ):
        floquet(mathieu(1.0, 1.0), method, order=3)


@pytest.mark.parametrize(
    "bad", [{"terms": 0}, {"terms": 2.5}, {"subintervals": -1}, {"terms": True}]
)
def test_bad_option_values_are_refused(bad):
    with pytest.raises(FloquetInputError):
        floquet(mathieu(1.0, 1.0), "cheb", **bad)


@pytest.mark.parametrize("tol", [0.0, -1e-3, 2.0, float("nan"), "x"])
def test_bad_tol_is_refused(tol):
    with pytest.raises(FloquetInputError, match="tol"):
        floquet(mathieu(1.0, 1.0), "cheb", tol=tol)


def test_bad_systems_are_refused():
    with pytest.raises(FloquetInputError, match="period"):
        PeriodicSystem.from_first_order(np.eye(2), 0.0)
    with pytest.raises(FloquetInputError, match="period"):
        PeriodicSystem.from_first_order(np.eye(2), -1.0)
    with pytest.raises(FloquetInputError, match="square"):
        PeriodicSystem.from_first_order(np.ones((2, 3)), 1.0)
    with pytest.raises(FloquetInputError, match="non-finite"):
        PeriodicSystem.from_first_order([[np.nan]], 1.0)
    with pytest.raises(FloquetInputError, match="one size"):
        PeriodicSystem.from_second_order(np.eye(2), np.eye(3), np.eye(2), 1.0)
    with pytest.raises(FloquetInputError, match="PeriodicSystem"):
        floquet(np.eye(2), "cheb")


@pytest.mark.parametrize(
    ("options", "fragment"),
    [
        ({"terms": 1_000_000}, "terms must be None or an integer 2…1000"),
        ({"subintervals": 1_000_000}, "subintervals must be None or an integer 1…10000"),
        ({"expm_constant": "maybe"}, "expm_constant must be True or False"),
    ],
)
def test_resolution_options_are_bounded(options, fragment):
    system = PeriodicSystem.from_second_order(np.eye(1), [[0.1]], [[1.0]], 2 * math.pi)
    with pytest.raises(FloquetInputError, match=fragment):
        floquet(system, "cheb", **options)


def test_a_fixed_resolution_too_large_for_memory_is_refused_before_any_work():
    # 10 unknown functions × 1000 terms: a 10,000-row system (800 MB), refused.
    K = FourierSeries(
        cos=np.stack([np.eye(10), 0.1 * np.eye(10)]), sin=np.zeros((2, 10, 10)), period=2 * math.pi
    )
    system = PeriodicSystem.from_fourier(
        2 * math.pi, damping=FourierSeries.constant(np.zeros((10, 10)), 2 * math.pi), stiffness=K
    )
    with pytest.raises(FloquetInputError, match="10000 rows"):
        floquet(system, "cheb-direct", terms=1000)
