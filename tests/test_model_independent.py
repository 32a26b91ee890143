"""An independent implementation of docs/model.md, end to end, against the package.

Written from docs/model.md alone, sharing no code with rotorstab.model: span integrals by
Gauss-Legendre quadrature in r, ψ averages by a 64-point rule, the trim by
scipy.optimize.fsolve, the perturbation matrices by central finite differences of the
equations of motion, and the Floquet transition matrix by DOP853. The package's trim
and its largest real exponent must agree with it.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

from rotorstab import floquet
from rotorstab.model import RotorParameters, build_system, trim

A_LIFT = 2.0 * math.pi
R_NODES, R_WEIGHTS = np.polynomial.legendre.leggauss(8)
R = 0.5 * (R_NODES + 1.0)
W_R = 0.5 * R_WEIGHTS
PSI = 2.0 * math.pi * np.arange(64) / 64


def _moments(prm, beta, zeta, dbeta, dzeta, psi, theta, lam):
    """M_beta, M_zeta of docs/model.md (scalars), by quadrature over the span."""
    mu, r = prm.mu, R
    if prm.hinge == "flap-lag":
        ut = (
            r * dzeta
            + r * math.cos(beta)
            + mu * math.cos(psi) * math.cos(beta) * math.sin(zeta)
            + mu * math.sin(psi) * math.cos(zeta)
            + lam * math.sin(beta) * math.sin(zeta)
        )
        up = (
            r * dbeta * math.cos(zeta)
            + r * math.sin(beta) * math.sin(zeta)
            + mu * math.cos(psi) * math.sin(beta)
            - lam * math.cos(beta)
        )
    else:
        ut = (
            r * dzeta * math.cos(beta)
            + r * math.cos(beta)
            + mu * math.cos(psi) * math.sin(zeta)
            + mu * math.sin(psi) * math.cos(zeta)
        )
        up = (
            r * dbeta
            + mu * math.cos(psi) * math.sin(beta) * math.cos(zeta)
            - lam * math.cos(beta)
            - mu * math.sin(psi) * math.sin(beta) * math.sin(zeta)
        )
    d = prm.cd0 / A_LIFT
    fz = ut * (theta * ut - up) + d * ut * up
    fy = -(up * (theta * ut - up) + d * ut * ut)
    g = 0.5 * prm.gamma
    if prm.hinge == "flap-lag":
        return g * math.cos(zeta) * np.sum(W_R * r * fz), g * np.sum(W_R * r * fy), np.sum(W_R * fz)
    return g * np.sum(W_R * r * fz), g * math.cos(beta) * np.sum(W_R * r * fy), np.sum(W_R * fz)


def _inflow(prm):
    ct = prm.sigma * prm.ct_sigma
    lam_i = fsolve(lambda x: x - ct / (2.0 * np.sqrt(prm.mu**2 + x**2)), [math.sqrt(ct / 2)])[0]
    return -lam_i


def _trim(prm):
    lam = _inflow(prm)

    def equations(x):
        th0, th1c, th1s, b0, z0 = x
        mb, mz, fz = [], [], []
        for psi in PSI:
            theta = th0 + th1c * math.cos(psi) + th1s * math.sin(psi)
            m1, m2, f = _moments(prm, b0, z0, 0.0, 0.0, psi, theta, lam)
            mb.append(m1), mz.append(m2), fz.append(f)
        mb, mz, fz = map(np.array, (mb, mz, fz))
        return [
            0.5 * A_LIFT * fz.mean() - prm.ct_sigma,
            prm.p**2 * b0 - mb.mean(),
            (mb * np.cos(PSI)).mean(),
            (mb * np.sin(PSI)).mean(),
            prm.omega_zeta**2 * z0 - mz.mean(),
        ]

    with warnings.catch_warnings():
        # fsolve warns when it cannot improve further; the residual is checked instead.
        warnings.simplefilter("ignore", RuntimeWarning)
        x = fsolve(equations, [0.25, 0.0, -0.1, 0.08, 0.0], xtol=1e-14)
    assert np.max(np.abs(equations(x))) < 1e-12
    return x, lam


def _residual(prm, x, lam, q, dq, ddq, psi):
    th0, th1c, th1s = x[:3]
    theta = th0 + th1c * math.cos(psi) + th1s * math.sin(psi)
    mb, mz, _ = _moments(prm, q[0], q[1], dq[0], dq[1], psi, theta, lam)
    p, wz = prm.p, prm.omega_zeta
    return np.array([
        ddq[0] + 2 * prm.zeta_beta * p * dq[0] + p * p * q[0] + 2 * q[0] * dq[1] - mb,
        ddq[1] + 2 * prm.zeta_zeta * wz * dq[1] + wz * wz * q[1] - 2 * q[0] * dq[0] - mz,
    ])  # fmt: skip


def _state_matrix(prm, x, lam, psi, h=1e-6):
    q0 = np.array([x[3], x[4]])
    zero = np.zeros(2)
    C, K = np.zeros((2, 2)), np.zeros((2, 2))
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        K[:, j] = (_residual(prm, x, lam, q0 + e, zero, zero, psi)
                   - _residual(prm, x, lam, q0 - e, zero, zero, psi)) / (2 * h)  # fmt: skip
        C[:, j] = (_residual(prm, x, lam, q0, e, zero, psi)
                   - _residual(prm, x, lam, q0, -e, zero, psi)) / (2 * h)  # fmt: skip
    return np.block([[np.zeros((2, 2)), np.eye(2)], [-K, -C]])


def _max_real_exponent(prm):
    x, lam = _trim(prm)

    def rhs(psi, y):
        return (_state_matrix(prm, x, lam, psi) @ y.reshape(4, 4)).ravel()

    sol = solve_ivp(rhs, (0, 2 * math.pi), np.eye(4).ravel(), method="DOP853",
                    rtol=1e-11, atol=1e-11)  # fmt: skip
    lam_max = np.max(np.abs(np.linalg.eigvals(sol.y[:, -1].reshape(4, 4))))
    return x, lam, math.log(lam_max) / (2 * math.pi)


CASES = [
    RotorParameters(),  # the default point of docs/model.md
    RotorParameters(hinge="lag-flap", mu=0.3, p=1.1, omega_zeta=0.7, gamma=8.0),
    RotorParameters(mu=0.2, p=1.3, omega_zeta=1.35, zeta_beta=0.01, zeta_zeta=0.02, cd0=0.0),
    RotorParameters(hinge="lag-flap", mu=0.0, p=1.0, omega_zeta=1.1, ct_sigma=0.1),
]


@pytest.mark.parametrize(
    "params", CASES, ids=lambda c: f"{c.hinge}-mu{c.mu}-p{c.p}-w{c.omega_zeta}"
)
def test_package_matches_an_independent_implementation(params):
    x, lam, nu = _max_real_exponent(params)
    state = trim(params)
    assert state.inflow == pytest.approx(lam, abs=1e-13)
    np.testing.assert_allclose(state.unknowns, x, rtol=0, atol=1e-10)
    # Finite differences (h = 1e-6) limit the independent value to about 1e-9.
    ours = floquet(build_system(params, state), "cheb", tol=1e-11).max_real_exponent
    assert ours == pytest.approx(nu, abs=1e-8)
