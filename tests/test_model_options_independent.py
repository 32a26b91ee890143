"""The model options against an independent implementation of docs/model-options.md.

Written from docs/model.md alone (the aerodynamics by Gauss-Legendre quadrature are those
of test_model_independent.py): the coupled pitch, the series springs as the inverse of
the hub-plus-rotated-blade flexibility (not the model's closed form), the exact inertia
terms written out, the general moment trim by scipy.optimize.fsolve on 64 azimuths,
central-difference perturbation matrices with the mass matrix inverted at every ψ, and
DOP853 for the transition matrix. The package's trim and largest real exponent must
agree with it.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve
from test_model_independent import A_LIFT, PSI, _inflow, _moments

from rotorstab import floquet
from rotorstab.model import RotorParameters, build_system, trim


def _pitch(prm, x, psi, q):
    th0, th1c, th1s = x[:3]
    return (th0 + th1c * math.cos(psi) + th1s * math.sin(psi)
            - prm.kp_beta * q[0] - prm.kp_zeta * q[1])  # fmt: skip


def _springs(prm, q, theta):
    flex = np.diag([1.0 / (prm.p**2 - 1.0), 1.0 / prm.omega_zeta**2])
    c, s = math.cos(theta), math.sin(theta)
    rot = np.array([[c, s], [-s, c]])
    big_r = prm.elastic_coupling
    k = np.linalg.inv((1.0 - big_r) * flex + big_r * rot @ flex @ rot.T)
    return k @ np.array([q[0] - prm.precone, q[1]])


def _inertia(prm, q, dq, ddq):
    b, z = q
    db, dz = dq
    if prm.inertia == "second-degree":
        return np.array([ddq[0] + b + 2 * b * dz, ddq[1] - 2 * b * db])
    sb, cb, sz, cz = math.sin(b), math.cos(b), math.sin(z), math.cos(z)
    if prm.hinge == "flap-lag":
        return np.array([
            cz**2 * ddq[0] - 2 * sz * cz * db * dz + 2 * sb * cz**2 * dz + sb * cb * cz**2,
            ddq[1] - 2 * sb * cz**2 * db + sz * cz * (db**2 - sb**2),
        ])  # fmt: skip
    return np.array([
        ddq[0] + sb * cb * (1 + dz) ** 2,
        cb**2 * ddq[1] - 2 * sb * cb * db * (1 + dz),
    ])  # fmt: skip


def _residual(prm, x, lam, q, dq, ddq, psi):
    theta = _pitch(prm, x, psi, q)
    mb, mz, _ = _moments(prm, q[0], q[1], dq[0], dq[1], psi, theta, lam)
    damping = np.array([2 * prm.zeta_beta * prm.p * dq[0],
                        2 * prm.zeta_zeta * prm.omega_zeta * dq[1]])  # fmt: skip
    return _inertia(prm, q, dq, ddq) + damping + _springs(prm, q, theta) - np.array([mb, mz])


def _trim(prm):
    lam = _inflow(prm)
    zero = (0.0, 0.0)

    def equations(x):
        q = (x[3], x[4])
        rb, rz, fz = [], [], []
        for psi in PSI:
            r = _residual(prm, x, lam, q, zero, zero, psi)
            _, _, f = _moments(prm, q[0], q[1], 0.0, 0.0, psi, _pitch(prm, x, psi, q), lam)
            rb.append(r[0]), rz.append(r[1]), fz.append(f)
        rb, rz, fz = map(np.array, (rb, rz, fz))
        return [
            0.5 * A_LIFT * fz.mean() - prm.ct_sigma,
            rb.mean(),
            (rb * np.cos(PSI)).mean(),
            (rb * np.sin(PSI)).mean(),
            rz.mean(),
        ]

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        x = fsolve(equations, [0.25, 0.0, -0.1, 0.08, 0.0], xtol=1e-14)
    assert np.max(np.abs(equations(x))) < 1e-12
    return x, lam


def _state_matrix(prm, x, lam, psi, h=1e-6):
    q0 = np.array([x[3], x[4]])
    zero = np.zeros(2)
    mats = []
    for which in range(3):  # K, C, M: derivatives by q, q', q''
        out = np.zeros((2, 2))
        for j in range(2):
            e = np.zeros(2)
            e[j] = h
            args = [[q0 + e, q0 - e], [zero + e, zero - e], [zero + e, zero - e]][which]
            plus = [q0, zero, zero]
            minus = [q0, zero, zero]
            plus[which], minus[which] = args
            out[:, j] = (_residual(prm, x, lam, *plus, psi)
                         - _residual(prm, x, lam, *minus, psi)) / (2 * h)  # fmt: skip
        mats.append(out)
    k, c, m = mats
    minv = np.linalg.inv(m)
    return np.block([[np.zeros((2, 2)), np.eye(2)], [-minv @ k, -minv @ c]])


def _max_real_exponent(prm):
    x, lam = _trim(prm)

    def rhs(psi, y):
        return (_state_matrix(prm, x, lam, psi) @ y.reshape(4, 4)).ravel()

    sol = solve_ivp(rhs, (0, 2 * math.pi), np.eye(4).ravel(), method="DOP853",
                    rtol=1e-11, atol=1e-11)  # fmt: skip
    lam_max = np.max(np.abs(np.linalg.eigvals(sol.y[:, -1].reshape(4, 4))))
    return x, lam, math.log(lam_max) / (2 * math.pi)


CASES = [
    RotorParameters(inertia="exact", hinge="lag-flap"),
    RotorParameters(inertia="exact", mu=0.3, p=1.1, omega_zeta=0.7),
    RotorParameters(mu=0.3, p=1.15, omega_zeta=0.8, elastic_coupling=0.6, kp_beta=0.4,
                    kp_zeta=-0.3, precone=0.04, zeta_zeta=0.01),
    RotorParameters(hinge="lag-flap", mu=0.2, p=1.2, omega_zeta=1.4, elastic_coupling=1.0,
                    inertia="exact", kp_zeta=0.2),
]  # fmt: skip


@pytest.mark.parametrize(
    "params", CASES, ids=lambda c: f"{c.hinge}-{c.inertia}-R{c.elastic_coupling}"
)
def test_options_match_an_independent_implementation(params):
    x, lam, nu = _max_real_exponent(params)
    state = trim(params)
    assert state.inflow == pytest.approx(lam, abs=1e-13)
    np.testing.assert_allclose(state.unknowns, x, rtol=0, atol=1e-10)
    ours = floquet(build_system(params, state), "cheb", tol=1e-11).max_real_exponent
    assert ours == pytest.approx(nu, abs=1e-8)
