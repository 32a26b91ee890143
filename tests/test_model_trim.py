"""Inflow and moment trim (docs/model.md, "Inflow and moment trim")."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from rotorstab.errors import ConfigError, ConvergenceError
from rotorstab.model import LIFT_SLOPE, RotorParameters, TrimState, build_system, inflow_ratio, trim
from rotorstab.model.trim import linear_trim, trim_residual

HINGES = ("flap-lag", "lag-flap")


def _reference_equations(params: RotorParameters, x, inflow, n_psi=64, n_r=8):
    """The five trim equations straight from docs/model.md's formulas, by brute quadrature.

    Independent of the package's closed-form span integrals and 8-point azimuth rule:
    Gauss-Legendre in r (exact for the degree-5 polynomials in r) and a 64-point
    azimuth rule (exact far beyond the degree-4 integrands).
    """
    th0, th1c, th1s, b, z = x
    lam, mu, d = inflow, params.mu, params.cd0 / (2 * math.pi)
    nodes, weights = np.polynomial.legendre.leggauss(n_r)
    r = 0.5 * (nodes + 1.0)[None, :]
    w = 0.5 * weights[None, :]
    psi = (2 * np.pi * np.arange(n_psi) / n_psi)[:, None]
    cp, sp = np.cos(psi), np.sin(psi)
    theta = th0 + th1c * cp + th1s * sp
    if params.hinge == "flap-lag":
        ut = r * np.cos(b) + mu * cp * np.cos(b) * np.sin(z) + mu * sp * np.cos(z)
        ut = ut + lam * np.sin(b) * np.sin(z)
        up = r * np.sin(b) * np.sin(z) + mu * cp * np.sin(b) - lam * np.cos(b)
    else:
        ut = r * np.cos(b) + mu * cp * np.sin(z) + mu * sp * np.cos(z)
        up = mu * cp * np.sin(b) * np.cos(z) - lam * np.cos(b) - mu * sp * np.sin(b) * np.sin(z)
    fz = ut * (theta * ut - up) + d * ut * up
    fy = -(up * (theta * ut - up) + d * ut**2)
    g2 = params.gamma / 2
    if params.hinge == "flap-lag":
        mb = g2 * np.cos(z) * (w * r * fz).sum(axis=1)
        mz = g2 * (w * r * fy).sum(axis=1)
    else:
        mb = g2 * (w * r * fz).sum(axis=1)
        mz = g2 * np.cos(b) * (w * r * fy).sum(axis=1)
    thrust = (LIFT_SLOPE / 2) * (w * fz).sum(axis=1)
    c, s = cp[:, 0], sp[:, 0]
    return np.array(
        [
            thrust.mean() - params.ct_sigma,
            params.p**2 * b - mb.mean(),
            (mb * c).mean(),
            (mb * s).mean(),
            params.omega_zeta**2 * z - mz.mean(),
        ]
    )


@pytest.mark.parametrize("mu", [0.0, 0.05, 0.2, 0.4, 0.6, 0.9])
def test_inflow_satisfies_momentum_theory(mu):
    params = RotorParameters(mu=mu)
    lam_i = -inflow_ratio(params)
    ct = params.sigma * params.ct_sigma
    # λ_i = C_T / (2√(μ² + λ_i²)), docs/model.md.
    assert lam_i == pytest.approx(ct / (2 * math.sqrt(mu**2 + lam_i**2)), rel=1e-14)
    if mu == 0.0:
        # Classical hover momentum theory: λ_i = √(C_T/2).
        assert lam_i == pytest.approx(math.sqrt(ct / 2), rel=1e-15)


@pytest.mark.parametrize("hinge", HINGES)
@pytest.mark.parametrize("mu", [0.0, 0.1, 0.25, 0.4, 0.6, 0.9])
def test_trim_residual_below_1e12(hinge, mu):
    params = RotorParameters(mu=mu, hinge=hinge)
    state = trim(params)
    assert state.residual < 1e-12
    # Independent check of the solution with docs/model.md's formulas by brute quadrature.
    ref = _reference_equations(params, state.unknowns, state.inflow)
    assert np.max(np.abs(ref)) < 1e-12
    assert state.inflow == inflow_ratio(params)


@pytest.mark.parametrize("hinge", HINGES)
def test_eight_azimuths_and_closed_form_span_integrals_are_exact(hinge):
    # At arbitrary unknowns (not only at the trim) the package's residual must equal
    # the brute-force quadrature: the integrands are trigonometric polynomials of
    # degree ≤ 4 in ψ (8 points exact) and polynomials of degree ≤ 5 in r.
    rng = np.random.default_rng(3)
    for _ in range(5):
        params = RotorParameters(
            hinge=hinge, mu=rng.uniform(0, 0.9), gamma=rng.uniform(2, 12), cd0=0.02
        )
        x = rng.uniform([0.1, -0.2, -0.3, -0.1, -0.1], [0.5, 0.2, 0.3, 0.2, 0.1])
        lam = -rng.uniform(0.005, 0.08)
        np.testing.assert_allclose(
            trim_residual(x, params, lam), _reference_equations(params, x, lam), atol=2e-15
        )


@pytest.mark.parametrize("hinge", HINGES)
@pytest.mark.parametrize(("gamma", "p"), [(5.0, 1.2), (5.0, 1.0), (10.0, 1.0), (2.0, 1.0)])
def test_hover_agrees_with_linear_closed_form(hinge, gamma, p):
    # docs/model.md hover closed form: θ₀ = 6(C_T/σ)/a + 1.5λ_i, β₀ = (γ/8)(θ₀ − 4λ_i/3)/p².
    # It replaces cos β₀ by 1 (relative error ~β₀²), drops ζ₀ terms (~β₀ζ₀, smaller) and
    # the drag factor (1 − d) on the inflow term (~d). So the relative error is bounded
    # by β₀² + 2d (the observed coefficient of β₀² is ≤ 0.7).
    params = RotorParameters(mu=0.0, hinge=hinge, gamma=gamma, p=p)
    state = trim(params)
    lam_i = -state.inflow
    theta0 = 6 * params.ct_sigma / LIFT_SLOPE + 1.5 * lam_i
    beta0 = (gamma / 8) * (theta0 - 4 * lam_i / 3) / p**2
    bound = state.beta0**2 + 2 * params.cd0 / LIFT_SLOPE
    assert abs(state.theta0 - theta0) <= bound * theta0
    assert abs(state.beta0 - beta0) <= bound * beta0
    # No cyclic pitch is needed in hover (axisymmetric).
    assert abs(state.theta1c) < 1e-14 and abs(state.theta1s) < 1e-14
    # The Newton first guess is this closed form at μ = 0.
    guess = linear_trim(params, state.inflow)
    assert guess[0] == pytest.approx(theta0, rel=1e-14)
    assert guess[3] == pytest.approx(beta0, rel=1e-14)


def test_default_values_of_the_model_doc():
    # docs/model.md: "At the defaults (flap-lag, μ = 0.4): θ₀ ≈ 0.285, θ₁c ≈ 0.040,
    # θ₁s ≈ −0.238, β₀ ≈ 0.081, ζ₀ ≈ −0.0021, λ ≈ −0.0125".
    # Agreement to the printed digits: within half a unit of the last digit.
    state = trim(RotorParameters())
    printed = {
        "theta0": (0.285, 3),
        "theta1c": (0.040, 3),
        "theta1s": (-0.238, 3),
        "beta0": (0.081, 3),
        "zeta0": (-0.0021, 4),
        "inflow": (-0.0125, 4),
    }
    for name, (value, digits) in printed.items():
        assert abs(getattr(state, name) - value) <= 0.5 * 10.0**-digits, name


def test_trim_state_is_frozen_and_named():
    state = trim(RotorParameters())
    assert isinstance(state, TrimState)
    assert state.iterations >= 1
    with pytest.raises(AttributeError):
        state.theta0 = 0.0  # type: ignore[misc]


def test_failure_raises_convergence_error_naming_point():
    params = RotorParameters(mu=0.3, gamma=7.0)
    with pytest.raises(ConvergenceError, match=r"mu=0\.3.*gamma=7\.0"):
        trim(params, max_iter=0)


def test_trim_and_build_are_fast():
    # Sweeps run thousands of points: one trim + build_system must take a few ms.
    params = RotorParameters()
    build_system(params)  # warm caches and imports
    start = time.perf_counter()
    for _ in range(20):
        build_system(params, trim(params))
    assert (time.perf_counter() - start) / 20 < 0.02


@pytest.mark.parametrize("field", ["p", "omega_zeta"])
@pytest.mark.parametrize("value", [1e-300, 1e-100, 1e-160])
def test_frequencies_too_small_to_trim_are_a_convergence_error(field, value):
    # Legal (> 0) but p² underflows: a clear ConvergenceError, not ZeroDivisionError,
    # OverflowError or a RuntimeWarning.
    with pytest.raises(ConvergenceError, match="trim"):
        trim(RotorParameters(**{field: value}))


@pytest.mark.parametrize(
    "args, kwargs, match",
    [
        (({"p": 1.2},), {}, "needs a RotorParameters"),
        ((RotorParameters(), "x"), {}, "trim_state must be a TrimState"),
        ((RotorParameters(blades=3),), {"full_mbc": "no"}, "full_mbc must be True or False"),
    ],
)
def test_build_system_refuses_wrong_types_clearly(args, kwargs, match):
    with pytest.raises(ConfigError, match=match):
        build_system(*args, **kwargs)
