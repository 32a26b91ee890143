"""Pitt–Peters dynamic inflow coupled to b blades (docs/dynamic-inflow.md).

Independent values: the rotating-frame system integrated by DOP853 (no multi-blade
coordinates), the decoupled limit σ → 0 (uniform-inflow blades plus the eigenvalues of
−(L M_ν)⁻¹), momentum theory's quasi-steady perturbation solved by root finding and
differentiated by finite differences, and the loads and moments of the model's velocity
formulas integrated over the span by Gauss–Legendre quadrature with the inflow
λ(r) = λ₀ + λ₁ r at every node.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq, linear_sum_assignment

from rotorstab.floquet import floquet
from rotorstab.model import RotorParameters, build_system, trim
from rotorstab.model.aerodynamics import residual, thrust_integral
from rotorstab.model.inflow import (
    APPARENT_MASS,
    gain_matrix,
    inflow_jacobians,
    inflow_state_names,
    inflow_system,
)
from rotorstab.sweep.point import evaluate_point_full

TWO_PI = 2.0 * math.pi


def _matched_gap(a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance between two multisets of complex numbers, optimally paired."""
    assert a.shape == b.shape
    cost = np.abs(a[:, None] - b[None, :])
    rows, cols = linear_sum_assignment(cost)
    return float(cost[rows, cols].max())


def _multipliers(params: RotorParameters, **kw) -> np.ndarray:
    return floquet(inflow_system(params, **kw), "cheb", 1e-11).multipliers


@pytest.mark.parametrize("hinge", ["flap-lag", "lag-flap"])
@pytest.mark.parametrize("blades", [1, 2, 3, 4, 5])
def test_rotating_frame_has_the_multiblade_multipliers(blades, hinge):
    params = RotorParameters(blades=blades, mu=0.3, hinge=hinge, inflow="pitt-peters")
    trim_state = trim(params)
    rotating = floquet(
        inflow_system(params, trim_state, frame="rotating"), "dop853", 1e-12
    ).multipliers
    mbc = floquet(inflow_system(params, trim_state), "cheb", 1e-12).multipliers
    assert rotating.size == mbc.size == 4 * blades + 3
    assert _matched_gap(rotating, mbc) < 1e-8


def test_hover_single_blade_is_periodic_and_matches_rotating_frame():
    # b = 1, 2 couple periodically even in hover; b >= 3 has constant coefficients.
    for blades in (1, 2):
        params = RotorParameters(blades=blades, mu=0.0, inflow="pitt-peters")
        assert not inflow_system(params).is_constant
    for blades in (3, 4, 5):
        params = RotorParameters(blades=blades, mu=0.0, inflow="pitt-peters")
        assert inflow_system(params).is_constant
    params = RotorParameters(blades=2, mu=0.0, hinge="lag-flap", inflow="pitt-peters")
    rotating = floquet(inflow_system(params, frame="rotating"), "dop853", 1e-12).multipliers
    assert _matched_gap(rotating, _multipliers(params)) < 1e-8


@pytest.mark.parametrize("mu", [0.0, 0.3])
@pytest.mark.parametrize("blades", [1, 3])
def test_vanishing_solidity_decouples(blades, mu):
    params = RotorParameters(blades=blades, mu=mu, sigma=1e-10, inflow="pitt-peters")
    trim_state = trim(params)
    coupled = _multipliers(params)
    uniform = floquet(build_system(params.replace(inflow="uniform", blades=1)), "cheb", 1e-11)
    gain = gain_matrix(mu, -trim_state.inflow)
    inflow_exponents = np.linalg.eigvals(-np.linalg.inv(gain @ APPARENT_MASS))
    expected = np.concatenate(
        [np.tile(uniform.multipliers, blades), np.exp(TWO_PI * inflow_exponents)]
    )
    assert _matched_gap(coupled, expected) < 1e-7


def _quasi_steady_collective(params: RotorParameters) -> np.ndarray:
    """Eigenvalues of one hovering blade whose inflow obeys momentum theory at once.

    The inflow λ = −λ_i solves σ t₀(q, q', λ) = 2 λ_i² at every instant (hover
    momentum theory, C_T = 2λ_i²); the flap-lag equations are then an autonomous
    nonlinear system, linearized here by central differences.
    """
    ts = trim(params)
    theta = ts.theta0

    def field(x: np.ndarray) -> np.ndarray:
        q, dq = (x[0], x[1]), (x[2], x[3])

        def momentum(lam_i: float) -> float:
            ct = params.sigma * thrust_integral(params, *q, 0.0, theta, -lam_i, *dq)
            return float(ct) - 2.0 * lam_i * lam_i

        lam_i = brentq(momentum, 1e-6, 1.0, xtol=1e-15, rtol=1e-15)
        r0 = np.array(residual(params, q, dq, (0.0, 0.0), 0.0, theta, -lam_i), dtype=float)
        return np.concatenate([x[2:], -r0])  # unit mass: q'' = −R(q, q', 0)

    x0 = np.array([ts.beta0, ts.zeta0, 0.0, 0.0])
    h = 1e-6
    jac = np.column_stack([(field(x0 + h * e) - field(x0 - h * e)) / (2 * h) for e in np.eye(4)])
    return np.linalg.eigvals(jac)


@pytest.mark.parametrize("hinge", ["flap-lag", "lag-flap"])
def test_hover_collective_reaches_momentum_theory_as_apparent_mass_vanishes(hinge):
    params = RotorParameters(blades=3, mu=0.0, hinge=hinge, p=1.1, inflow="pitt-peters")
    expected = _quasi_steady_collective(params)
    names = inflow_state_names(3)
    idx = [names.index(n) for n in ("beta0", "zeta0", "beta0'", "zeta0'", "nu0")]
    gaps = []
    for eps in (1e-4, 1e-6):
        system = inflow_system(params, apparent_mass=eps * APPARENT_MASS)
        a = system.state_matrix(0.0)[np.ix_(idx, idx)]
        eig = np.linalg.eigvals(a)
        slow = eig[np.argsort(eig.real)[1:]]  # the fifth, ν₀, goes to −∞
        gaps.append(_matched_gap(slow, expected))
    assert gaps[1] < 1e-5
    assert gaps[1] < 0.1 * gaps[0]  # converging, not a coincidence
    # With the real apparent mass the dynamic inflow differs visibly from the limit.
    a = inflow_system(params).state_matrix(0.0)[np.ix_(idx, idx)]
    eig = np.linalg.eigvals(a)
    assert _matched_gap(eig[np.argsort(eig.real)[1:]], expected) > 1e-3


# ---------------------------------------------------------------- Jacobian blocks
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(8)
_R, _W = 0.5 * (_NODES + 1.0), 0.5 * _WEIGHTS


def _quadrature_loads(params, beta, zeta, dbeta, dzeta, psi, theta, lam0, lam1):
    """(M_β, M_ζ, t₀, t₁) from the model's U_T, U_P with λ(r) at each span node."""
    mu, lam = params.mu, lam0 + lam1 * _R
    cb, sb, cz, sz = math.cos(beta), math.sin(beta), math.cos(zeta), math.sin(zeta)
    cp, sp, r = math.cos(psi), math.sin(psi), _R
    if params.hinge == "flap-lag":
        u_t = r * dzeta + r * cb + mu * cp * cb * sz + mu * sp * cz + lam * sb * sz
        u_p = r * dbeta * cz + r * sb * sz + mu * cp * sb - lam * cb
    else:
        u_t = r * dzeta * cb + r * cb + mu * cp * sz + mu * sp * cz
        u_p = r * dbeta + mu * cp * sb * cz - lam * cb - mu * sp * sb * sz
    theta = theta - params.kp_beta * beta - params.kp_zeta * zeta
    d = params.cd0 / (2 * math.pi)
    f_z = u_t * (theta * u_t - u_p) + d * u_t * u_p
    f_y = -(u_p * (theta * u_t - u_p) + d * u_t**2)
    half_g = 0.5 * params.gamma
    if params.hinge == "flap-lag":
        m_b, m_z = half_g * cz * (_W @ (r * f_z)), half_g * (_W @ (r * f_y))
    else:
        m_b, m_z = half_g * (_W @ (r * f_z)), half_g * cb * (_W @ (r * f_y))
    return np.array([m_b, m_z, math.pi * (_W @ f_z), math.pi * (_W @ (r * f_z))])


@pytest.mark.parametrize(
    "changes",
    [
        {"hinge": "flap-lag"},
        {"hinge": "lag-flap"},
        {"hinge": "flap-lag", "kp_beta": 0.4, "kp_zeta": -0.3},
        {"hinge": "lag-flap", "kp_beta": -0.2, "kp_zeta": 0.5},
    ],
)
def test_jacobian_blocks_match_quadrature_differences(changes):
    params = RotorParameters(mu=0.35, inflow="pitt-peters", **changes)
    ts = trim(params)
    psi = np.array([0.3, 1.9, 4.4])
    jac = inflow_jacobians(params, ts, psi)
    h = 1e-6
    for n, angle in enumerate(psi):
        theta = ts.theta0 + ts.theta1c * math.cos(angle) + ts.theta1s * math.sin(angle)
        x0 = np.array([ts.beta0, ts.zeta0, 0.0, 0.0, ts.inflow, 0.0])

        def loads(x, angle=angle, theta=theta):
            return _quadrature_loads(params, *x[:4], angle, theta, x[4], x[5])

        fd = np.column_stack([(loads(x0 + h * e) - loads(x0 - h * e)) / (2 * h) for e in np.eye(6)])
        # Moments enter R with a minus sign; the thrust rows are t₀, t₁ themselves.
        ours = jac[n][:, [0, 1, 2, 3, 6, 7]] * np.array([-1, -1, 1, 1])[:, None]
        # R also holds inertia and springs in the (β, ζ, β', ζ') columns: compare the
        # moments' inflow columns and every column of the load rows.
        assert np.allclose(ours[:2, 4:], fd[:2, 4:], rtol=1e-7, atol=1e-9)
        assert np.allclose(ours[2:], fd[2:], rtol=1e-7, atol=1e-9)


def test_loads_rows_sum_to_rotor_coefficients():
    # C_s, C_c are the r-weighted loads times sin ψ_k, cos ψ_k: check the ν-block of the
    # inflow equations of b = 3 in hover against its closed form from the blade rows.
    params = RotorParameters(blades=3, mu=0.0, inflow="pitt-peters")
    ts = trim(params)
    jac = inflow_jacobians(params, ts, np.array([0.0]))[0]
    system = inflow_system(params, ts)
    a = system.state_matrix(0.0)[12:, 12:]
    # In hover ∂t₀/∂λ₀, ∂t₁/∂λ₁ do not depend on ψ; Σ_k sin² ψ_k = b/2.
    t0_l0, t1_l1 = jac[2, 6], jac[3, 7]
    h = -params.sigma * np.diag([t0_l0, 0.5 * t1_l1, 0.5 * t1_l1])
    # ∂t₀/∂λ₁ and ∂t₁/∂λ₀ couple ν₀ only to itself in hover (Σ_k sin ψ_k = 0).
    expected = np.linalg.solve(APPARENT_MASS, h - np.linalg.inv(gain_matrix(0.0, -ts.inflow)))
    assert np.allclose(a, expected, rtol=1e-12, atol=1e-12)


def test_build_system_ignores_full_mbc_and_lists_every_exponent():
    params = RotorParameters(blades=4, mu=0.2, inflow="pitt-peters")
    for full in (True, False):
        system = build_system(params, full_mbc=full)
        assert system.order == 1 and system.state_dim == 4 * 4 + 3
        assert [system.state_names[i] for i in system.inflow_states] == ["nu0", "nus", "nuc"]
    row, exponents = evaluate_point_full({**params.as_dict(), "index": 0}, "cheb", 1e-8, {}, False)
    assert row["status"] in ("ok", "unstable")
    assert len(exponents) == 4 * 4 + 3


@pytest.mark.slow
@pytest.mark.parametrize("hinge", ["flap-lag", "lag-flap"])
def test_periodic_trim_and_exact_inertia_rotating_frame(hinge):
    # Every option: periodic orbit (M(ψ) periodic with exact inertia), couplings, precone.
    params = RotorParameters(
        blades=3, mu=0.3, hinge=hinge, inflow="pitt-peters", inertia="exact",
        trim="moment-periodic", precone=0.05, kp_beta=0.2, elastic_coupling=0.5, p=1.15,
    )  # fmt: skip
    trim_state = trim(params)
    rotating = floquet(
        inflow_system(params, trim_state, frame="rotating"), "dop853", 1e-12
    ).multipliers
    mbc = floquet(inflow_system(params, trim_state), "cheb", 1e-12).multipliers
    assert _matched_gap(rotating, mbc) < 1e-8


def test_batch_engine_hands_pitt_peters_points_to_the_coupled_system():
    from rotorstab.sweep.batch import evaluate_items

    uniform = RotorParameters(mu=0.3).as_dict()
    coupled = RotorParameters(mu=0.3, inflow="pitt-peters").as_dict()
    entries = evaluate_items([(0, uniform), (1, coupled), (2, uniform)], "cheb", 1e-9, {}, False)
    assert [len(e["exponents"]) for e in entries] == [4, 7, 4]
    direct = floquet(inflow_system(RotorParameters(mu=0.3, inflow="pitt-peters")), "dop853", 1e-11)
    assert abs(entries[1]["row"]["max_real_exponent"] - direct.max_real_exponent) < 1e-9


def test_case_key_is_categorical_and_sweepable():
    from rotorstab.sweep.case import CaseError, parse_case

    text = "name: w\nparameters:\n  blades: [1, 3]\n  inflow: [uniform, pitt-peters]\n"
    case = parse_case(text, "case.yaml")
    assert case.parameters["inflow"] == ("uniform", "pitt-peters")
    assert "inflow" in case.swept()
    with pytest.raises(CaseError, match=r"case\.yaml.*inflow.*'uniform', 'pitt-peters'"):
        parse_case("name: w\nparameters:\n  inflow: dynamic\n", "case.yaml")


@pytest.mark.parametrize("blades", [3, 4, 5])
def test_hover_inflow_couples_only_collective_and_first_cyclic(blades):
    # docs/dynamic-inflow.md: in multi-blade coordinates ν₀ couples to the collective, ν_s and
    # ν_c to the first cyclic pair; the differential and higher cyclics stay uncoupled.
    params = RotorParameters(blades=blades, mu=0.0, inflow="pitt-peters")
    system = inflow_system(params)
    a = system.state_matrix(0.0)
    names = system.state_names
    nu = list(system.inflow_states)
    groups = {"nu0": ("0",), "nus": ("1c", "1s"), "nuc": ("1c", "1s")}
    for i in nu:
        for j, name in enumerate(names[: 4 * blades]):
            allowed = name.rstrip("'").endswith(groups[names[i]])
            if not allowed:
                assert a[i, j] == 0.0 and a[j, i] == 0.0, (names[i], name)
    # ... and the coupling is really there.
    assert abs(a[nu[0], names.index("beta0'")]) > 0 and abs(a[nu[1], names.index("beta1c")]) > 0
