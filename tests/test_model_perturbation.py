"""Perturbation matrices of one blade (docs/model.md, "Perturbation equations")."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rotorstab.model import RotorParameters, TrimState, blade_matrices, blade_system, trim
from rotorstab.model.perturbation import blade_jacobians

sp = pytest.importorskip("sympy")

HINGES = ("flap-lag", "lag-flap")
TWO_PI = 2 * math.pi

# Symbols of the independent derivation.
B, Z, DB, DZ, DDB, DDZ, PSI, R = sp.symbols("beta zeta dbeta dzeta ddbeta ddzeta psi r")
TH0, TH1C, TH1S, MU, LAM, GAM, D, P, WZ, ZB, ZZ = sp.symbols(
    "theta0 theta1c theta1s mu lam gamma d p omega_zeta zeta_beta zeta_zeta"
)
STATE = (B, Z, DB, DZ, DDB, DDZ)
ARGS = (B, Z, PSI, TH0, TH1C, TH1S, MU, LAM, GAM, D, P, WZ, ZB, ZZ)


def _symbolic_jacobian(hinge):
    """∂R/∂(β, ζ, β', ζ', β'', ζ'') at zero rates, from docs/model.md's formulas by sympy."""
    c, s = sp.cos, sp.sin
    if hinge == "flap-lag":  # docs/model.md, Kaza & Kvaternik (1979) eqs. 21b, 21c
        ut = R * DZ + R * c(B) + MU * c(PSI) * c(B) * s(Z) + MU * s(PSI) * c(Z) + LAM * s(B) * s(Z)
        up = R * DB * c(Z) + R * s(B) * s(Z) + MU * c(PSI) * s(B) - LAM * c(B)
    else:  # eqs. 22b, 22c
        ut = R * DZ * c(B) + R * c(B) + MU * c(PSI) * s(Z) + MU * s(PSI) * c(Z)
        up = R * DB + MU * c(PSI) * s(B) * c(Z) - LAM * c(B) - MU * s(PSI) * s(B) * s(Z)
    theta = TH0 + TH1C * c(PSI) + TH1S * s(PSI)
    fz = ut * (theta * ut - up) + D * ut * up
    fy = -(up * (theta * ut - up) + D * ut**2)
    if hinge == "flap-lag":  # eqs. 29
        mb = GAM / 2 * sp.integrate(sp.expand(R * c(Z) * fz), (R, 0, 1))
        mz = GAM / 2 * sp.integrate(sp.expand(R * fy), (R, 0, 1))
    else:  # eqs. 30
        mb = GAM / 2 * sp.integrate(sp.expand(R * fz), (R, 0, 1))
        mz = GAM / 2 * sp.integrate(sp.expand(R * c(B) * fy), (R, 0, 1))
    # Eq. 13 with docs/model.md's −2ββ' sign in the lag equation.
    rb = DDB + 2 * ZB * P * DB + P**2 * B + 2 * B * DZ - mb
    rz = DDZ + 2 * ZZ * WZ * DZ + WZ**2 * Z - 2 * B * DB - mz
    zero_rates = {DB: 0, DZ: 0, DDB: 0, DDZ: 0}
    jac = [[sp.diff(res, x).subs(zero_rates) for x in STATE] for res in (rb, rz)]
    return sp.lambdify(ARGS, jac, modules="numpy")


@pytest.fixture(scope="module", params=HINGES)
def symbolic(request):
    return request.param, _symbolic_jacobian(request.param)


def _random_point(rng, hinge):
    params = RotorParameters(
        hinge=hinge,
        p=rng.uniform(0.8, 1.6),
        omega_zeta=rng.uniform(0.3, 1.8),
        mu=rng.uniform(0.0, 0.9),
        gamma=rng.uniform(2.0, 12.0),
        cd0=rng.uniform(0.0, 0.03),
        zeta_beta=rng.uniform(0.0, 0.05),
        zeta_zeta=rng.uniform(0.0, 0.05),
    )
    # Arbitrary linearization point: the Jacobian formula does not need a trim.
    state = TrimState(
        theta0=rng.uniform(0.1, 0.4),
        theta1c=rng.uniform(-0.2, 0.2),
        theta1s=rng.uniform(-0.3, 0.1),
        beta0=rng.uniform(-0.1, 0.25),
        zeta0=rng.uniform(-0.1, 0.1),
        inflow=-rng.uniform(0.0, 0.08),
    )
    return params, state


def _evaluate(func, params, state, psi):
    values = [
        np.asarray(
            np.broadcast_to(
                np.array(
                    func(
                        state.beta0, state.zeta0, s, state.theta0, state.theta1c, state.theta1s,
                        params.mu, state.inflow, params.gamma, params.cd0 / (2 * np.pi), params.p,
                        params.omega_zeta, params.zeta_beta, params.zeta_zeta,
                    ),
                    dtype=float,
                ),
                (2, 6),
            )
        )
        for s in psi
    ]  # fmt: skip
    jac = np.array(values)
    return jac[:, :, 4:6], jac[:, :, 2:4], jac[:, :, 0:2]


def test_complex_step_matches_symbolic_derivation(symbolic):
    hinge, func = symbolic
    rng = np.random.default_rng(11 if hinge == "flap-lag" else 12)
    for _ in range(6):
        params, state = _random_point(rng, hinge)
        psi = rng.uniform(0, TWO_PI, 5)
        m_sym, c_sym, k_sym = _evaluate(func, params, state, psi)
        m, c, k = blade_jacobians(params, state, psi)
        np.testing.assert_allclose(m, m_sym, rtol=0, atol=1e-14)
        np.testing.assert_allclose(c, c_sym, rtol=0, atol=1e-12)
        np.testing.assert_allclose(k, k_sym, rtol=0, atol=1e-12)
        # The Fourier series are the same functions.
        c_series, k_series = blade_matrices(params, state)
        np.testing.assert_allclose(c_series(psi), c_sym, rtol=0, atol=1e-12)
        np.testing.assert_allclose(k_series(psi), k_sym, rtol=0, atol=1e-12)


def test_mass_is_identity():
    # docs/model.md: M = ∂R/∂q'' is the identity.
    params = RotorParameters()
    m, _, _ = blade_jacobians(params, trim(params), np.linspace(0, 6, 7))
    assert np.array_equal(m, np.broadcast_to(np.eye(2), m.shape))


@pytest.mark.parametrize("hinge", HINGES)
@pytest.mark.parametrize("mu", [0.0, 0.2, 0.4, 0.8])
def test_fourier_series_equal_direct_jacobians(hinge, mu):
    params = RotorParameters(hinge=hinge, mu=mu, gamma=8.0, cd0=0.015)
    state = trim(params)
    c_series, k_series = blade_matrices(params, state)
    psi = np.random.default_rng(5).uniform(-10, 20, 200)
    _, c, k = blade_jacobians(params, state, psi)
    np.testing.assert_allclose(c_series(psi), c, rtol=0, atol=1e-13)
    np.testing.assert_allclose(k_series(psi), k, rtol=0, atol=1e-13)
    # U_T, U_P, θ are of degree 1 in ψ, the moments of degree 3: at most 3 harmonics.
    assert c_series.num_harmonics <= 3 and k_series.num_harmonics <= 3
    if mu == 0.0:  # hover is axisymmetric: constant coefficients
        assert c_series.is_constant and k_series.is_constant
    else:
        assert k_series.num_harmonics == 3


def test_blade_system_layout():
    params = RotorParameters()
    system = blade_system(params)
    assert system.order == 2 and system.n == 2 and system.period == pytest.approx(TWO_PI)
    assert system.is_fourier and system.repeats == 1
    np.testing.assert_array_equal(system.mass(1.0), np.eye(2))
    a = system.state_matrix(0.7)
    _, c, k = blade_jacobians(params, trim(params), [0.7])
    # State order (Δβ, Δζ, Δβ', Δζ').
    np.testing.assert_allclose(a[2:, :2], -k[0], atol=1e-13)
    np.testing.assert_allclose(a[2:, 2:], -c[0], atol=1e-13)
    np.testing.assert_array_equal(a[:2, 2:], np.eye(2))


@pytest.mark.parametrize(("gamma", "p", "omega_zeta"), [(5.0, 1.0, 1.2), (8.0, 1.15, 0.7)])
def test_lag_flap_hover_matches_seed_003_eq_45(gamma, p, omega_zeta):
    # Kaza & Kvaternik (1979) eq. 45 (lag-flap, hover, zero structural damping), with A = 4λ_i/3 and
    # C = 2λ_i² (eq. 46 for uniform inflow):
    #   C_ββ = γ/8                      C_βζ = 2β₀ − (γ/8)(2θ₀ − A)
    #   C_ζβ = (γ/8)(θ₀ − 2A) − 2β₀     C_ζζ = (γ/8)(2C_d0/a + Aθ₀)
    #   K_ββ = p² + (γ/8)·2β₀(θ₀ − A)   K_βζ = 0
    #   K_ζβ = (γ/8)·3β₀(C − Aθ₀ − C_d0/a)  K_ζζ = ω_ζ²
    # Eq. 45 keeps the first order in β₀ (sin β₀ → β₀, cos β₀ → 1) and drops C_d0/a
    # against 1 (the (1 − d) factor of U_T U_P in F_z). The exact Jacobian has the
    # factors cos^n β₀, sin β₀ cos^m β₀ and (1 − d), so each aerodynamic term differs
    # from eq. 45 by a relative O(β₀²) + O(d): the bound used is 2(β₀² + d) relative.
    params = RotorParameters(mu=0.0, hinge="lag-flap", gamma=gamma, p=p, omega_zeta=omega_zeta)
    state = trim(params)
    g8, b0, th = gamma / 8, state.beta0, state.theta0
    lam_i, d = -state.inflow, params.cd0 / (2 * math.pi)
    a_, c_ = 4 * lam_i / 3, 2 * lam_i**2
    # (inertial/structural part, aerodynamic part) of each entry.
    c45 = [
        [(0.0, g8), (2 * b0, -g8 * (2 * th - a_))],
        [(-2 * b0, g8 * (th - 2 * a_)), (0.0, g8 * (2 * d + a_ * th))],
    ]
    k45 = [
        [(p**2, g8 * 2 * b0 * (th - a_)), (0.0, 0.0)],
        [(0.0, g8 * 3 * b0 * (c_ - a_ * th - d)), (omega_zeta**2, 0.0)],
    ]
    c_series, k_series = blade_matrices(params, state)
    assert c_series.is_constant and k_series.is_constant
    c, k = c_series.mean(), k_series.mean()
    for exact, eq45 in ((c, c45), (k, k45)):
        for i in range(2):
            for j in range(2):
                inertial, aero = eq45[i][j]
                bound = 2 * (b0**2 + d) * abs(aero) + 1e-15
                assert abs(exact[i, j] - inertial - aero) <= bound, (i, j)
    assert k[0, 1] == 0.0  # ζ does not enter the lag-flap hover kinematics at all
