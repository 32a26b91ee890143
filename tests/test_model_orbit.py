"""The periodic trim orbit (``trim: fixed``, ``trim: moment-periodic``; docs/model-options.md).

Independent checks: the orbit integrated as an initial-value problem by DOP853 comes
back to itself after 2π; its inflow satisfies momentum theory with a thrust computed
here by Gauss quadrature; in hover fixed controls at the moment-trim controls give the
moment trim; the multi-blade system with a periodic mass matrix has the single
blade's multipliers, each b times.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rotorstab import floquet
from rotorstab.model import RotorParameters, build_system, trim
from rotorstab.model.aerodynamics import residual
from rotorstab.model.orbit import ORBIT_TOL, orbit_residual
from rotorstab.sweep.point import evaluate_point

HINGES = ("flap-lag", "lag-flap")
TWO_PI = 2.0 * math.pi


def _nu(prm, state=None, full_mbc=False, tol=1e-11):
    state = trim(prm) if state is None else state
    return floquet(build_system(prm, state, full_mbc=full_mbc), "cheb", tol=tol)


@pytest.mark.parametrize("hinge", HINGES)
@pytest.mark.parametrize("inertia", ["second-degree", "exact"])
def test_hover_fixed_controls_at_moment_trim_controls_give_the_moment_trim(hinge, inertia):
    moment = RotorParameters(mu=0.0, hinge=hinge, inertia=inertia, p=1.1, omega_zeta=0.8)
    s0 = trim(moment)
    fixed = moment.replace(trim="fixed", theta0=s0.theta0, theta1c=s0.theta1c,
                           theta1s=s0.theta1s)  # fmt: skip
    s1 = trim(fixed)
    # The hover orbit is constant: no harmonic above rounding.
    assert np.max(np.abs(s1.orbit.cos[1:])) < 1e-12 and np.max(np.abs(s1.orbit.sin)) < 1e-12
    assert s1.beta0 == pytest.approx(s0.beta0, abs=1e-10)
    assert s1.zeta0 == pytest.approx(s0.zeta0, abs=1e-10)
    assert s1.inflow == pytest.approx(s0.inflow, abs=1e-10)
    assert s1.ct_sigma == pytest.approx(moment.ct_sigma, abs=1e-9)
    assert _nu(fixed, s1).max_real_exponent == pytest.approx(
        _nu(moment, s0).max_real_exponent, abs=1e-9
    )
    # moment-periodic in hover is the moment trim too (docs/model.md).
    s2 = trim(moment.replace(trim="moment-periodic"))
    assert np.allclose(s2.unknowns, s0.unknowns, rtol=0, atol=1e-10)


def _integrate_orbit(prm, state):
    """q_e(0), q_e'(0) integrated over 2π by DOP853 with q'' from R = 0 (linear in q'')."""
    controls = (state.theta0, state.theta1c, state.theta1s)

    def rhs(psi, y):
        theta = controls[0] + controls[1] * math.cos(psi) + controls[2] * math.sin(psi)
        q, dq = (y[0], y[1]), (y[2], y[3])
        r0 = np.array(residual(prm, q, dq, (0.0, 0.0), psi, theta, state.inflow))
        mass = np.column_stack(
            [np.array(residual(prm, q, dq, e, psi, theta, state.inflow)) - r0
             for e in ((1.0, 0.0), (0.0, 1.0))]
        )  # fmt: skip
        return np.concatenate([y[2:], np.linalg.solve(mass, -r0)])

    (b, z), (db, dz), _ = state.orbit.states(np.array([0.0]))
    y0 = np.array([b[0], z[0], db[0], dz[0]])
    sol = solve_ivp(rhs, (0.0, TWO_PI), y0, method="DOP853", rtol=1e-12, atol=1e-13)
    return y0, sol.y[:, -1]


@pytest.mark.parametrize(
    "options",
    [
        {"trim": "moment-periodic", "inertia": "exact", "hinge": "lag-flap"},
        {"trim": "moment-periodic", "elastic_coupling": 0.5, "kp_beta": 0.3, "precone": 0.03},
        {"trim": "fixed", "theta0": 0.25, "theta1c": 0.03, "theta1s": -0.15, "inertia": "exact",
         "kp_zeta": 0.2},
    ],
)  # fmt: skip
def test_orbit_is_a_periodic_solution(options):
    # Lag damping makes the orbit attracting, so one period of integration suffices.
    prm = RotorParameters(mu=0.35, p=1.12, omega_zeta=0.75, zeta_zeta=0.02, **options)
    state = trim(prm)
    assert state.residual <= ORBIT_TOL
    assert state.orbit.harmonics > 3  # the orbit has many harmonics in forward flight
    y0, y1 = _integrate_orbit(prm, state)
    assert np.max(np.abs(y1 - y0)) < 1e-8
    # The residual on azimuths the solver never used.
    psi = np.random.default_rng(0).uniform(0, TWO_PI, 50)
    controls = (state.theta0, state.theta1c, state.theta1s)
    assert np.max(np.abs(orbit_residual(prm, state.orbit, controls, state.inflow, psi))) < 1e-10
    if prm.trim == "moment-periodic":
        # First flap harmonics vanish; the thrust is the given C_T/σ.
        assert abs(state.orbit.cos[1, 0]) < 1e-12 and abs(state.orbit.sin[1, 0]) < 1e-12
        assert state.ct_sigma == pytest.approx(prm.ct_sigma, abs=1e-10)
        assert abs(state.orbit.cos[1, 1]) > 1e-5  # the cyclic lag response is kept


def test_fixed_controls_inflow_is_consistent_with_the_thrust():
    # Thrust by Gauss-Legendre in r and a 512-point ψ average of the model's F_z
    # (flap-lag kinematics, written out here), then momentum theory.
    prm = RotorParameters(mu=0.3, trim="fixed", theta0=0.22, theta1c=0.02, theta1s=-0.12,
                          kp_beta=0.2)  # fmt: skip
    state = trim(prm)
    psi = TWO_PI * np.arange(512) / 512
    (b, z), (db, dz), _ = state.orbit.states(psi)
    nodes, weights = np.polynomial.legendre.leggauss(6)
    r, w = 0.5 * (nodes + 1.0), 0.5 * weights
    mu, lam = prm.mu, state.inflow
    theta = (state.theta0 + state.theta1c * np.cos(psi) + state.theta1s * np.sin(psi)
             - prm.kp_beta * b)  # fmt: skip
    rr = r[:, None]
    ut = (rr * dz + rr * np.cos(b) + mu * np.cos(psi) * np.cos(b) * np.sin(z)
          + mu * np.sin(psi) * np.cos(z) + lam * np.sin(b) * np.sin(z))  # fmt: skip
    up = (rr * db * np.cos(z) + rr * np.sin(b) * np.sin(z) + mu * np.cos(psi) * np.sin(b)
          - lam * np.cos(b))  # fmt: skip
    d = prm.cd0 / TWO_PI
    fz = ut * (theta * ut - up) + d * ut * up
    ct_sigma = math.pi * float(np.mean(w @ fz))  # (a/2)⟨∫F_z⟩, a = 2π
    assert state.ct_sigma == pytest.approx(ct_sigma, abs=1e-12)
    ct, lam_i = prm.sigma * ct_sigma, -state.inflow
    assert lam_i == pytest.approx(ct / (2.0 * math.sqrt(mu**2 + lam_i**2)), rel=1e-12)
    # β₀, ζ₀ are the orbit's means.
    assert state.beta0 == pytest.approx(float(np.mean(b)), abs=1e-14)


@pytest.mark.parametrize("blades", [3, 4])
def test_multiblade_invariance_with_periodic_mass(blades):
    prm = RotorParameters(blades=blades, mu=0.3, hinge="lag-flap", inertia="exact",
                          trim="moment-periodic", zeta_zeta=0.01)  # fmt: skip
    state = trim(prm)
    system = build_system(prm, state, full_mbc=True)
    mass = system.fourier("mass")
    assert mass is not None and mass.num_harmonics > 0  # M_NR(ψ) is periodic
    blade = _nu(prm, state, full_mbc=False, tol=1e-12)
    mbc = floquet(system, "cheb", tol=1e-12)
    want = np.sort_complex(np.repeat(blade.multipliers, blades))
    got = np.sort_complex(mbc.multipliers)
    assert np.allclose(np.abs(got), np.abs(want), rtol=0, atol=1e-9)
    assert mbc.max_real_exponent == pytest.approx(blade.max_real_exponent, abs=1e-9)
    # The direct formulation and an integrator agree on the periodic-mass system.
    check = floquet(system, "dop853", tol=1e-9)
    assert check.max_real_exponent == pytest.approx(mbc.max_real_exponent, abs=1e-8)


@pytest.mark.parametrize(
    ("hinge", "inertia", "low", "high"),
    [("flap-lag", "second-degree", 0.05, 0.07), ("lag-flap", "exact", 0.35, 0.37)],
)
def test_moment_periodic_moves_the_wu_sinha_rotor_exponent(hinge, inertia, low, high):
    # Wu & Sinha's rotor at μ = 0.4: keeping the cyclic lag response moves the largest
    # exponent by 6 % (flap-lag, second-degree) to 36 % (lag-flap, exact), as the
    # issue reports from another implementation of the model.
    prm = RotorParameters(hinge=hinge, inertia=inertia)
    nu0 = _nu(prm).max_real_exponent
    nu1 = _nu(prm.replace(trim="moment-periodic")).max_real_exponent
    assert low < (nu1 - nu0) / nu0 < high


def test_sweep_rows_of_periodic_trims():
    point = {"index": 3, "mu": 0.3, "trim": "fixed", "theta0": 0.22, "theta1s": -0.1}
    row = evaluate_point(point, "cheb", 1e-9, {}, False)
    state = trim(RotorParameters(mu=0.3, trim="fixed", theta0=0.22, theta1s=-0.1))
    assert row["status"] in ("ok", "unstable")
    assert row["ct_sigma"] == state.ct_sigma != 0.2  # the thrust produced
    assert (row["theta0"], row["theta1c"], row["theta1s"]) == (0.22, 0.0, -0.1)
    assert row["beta0"] == state.beta0 and row["trim_residual"] <= ORBIT_TOL
    # An orbit that cannot be found is a failed row saying so: full collective on a
    # soft, heavy blade folds it far outside any periodic solution Newton reaches.
    bad = {"index": 4, "mu": 0.9, "trim": "fixed", "theta0": 0.6, "theta1s": 0.6,
           "p": 1.0, "omega_zeta": 0.05, "gamma": 100.0}  # fmt: skip
    row = evaluate_point(bad, "cheb", 1e-9, {}, False)
    assert row["status"] in ("failed", "suspect"), row
    assert row["reason"]


def test_outside_the_small_angle_model_is_suspect():
    # docs/model-options.md, "Validity": a flap-lag hover point at ω_ζ < 0.09 trims to ζ₀ ≈ −1 rad.
    row = evaluate_point({"index": 0, "mu": 0.0, "omega_zeta": 0.05}, "cheb", 1e-9, {}, False)
    assert row["status"] == "suspect" and "outside the small-angle model" in row["reason"]
    assert trim(RotorParameters(mu=0.0, omega_zeta=0.05)).validity
    # Wu & Sinha's point at μ = 0.4 reaches θ ≈ 0.53 on the retreating side and stays ok.
    assert not trim(RotorParameters()).validity


@pytest.mark.parametrize(
    "options",
    [
        {"hinge": "lag-flap", "trim": "fixed", "theta0": 0.24, "theta1c": 0.02,
         "theta1s": -0.12, "kp_beta": 0.2, "elastic_coupling": 0.3},
        {"hinge": "flap-lag", "trim": "moment-periodic", "kp_zeta": -0.2, "precone": 0.04},
    ],
)  # fmt: skip
def test_perturbation_along_the_orbit_is_the_linearized_flow(options):
    # The monodromy matrix of the nonlinear equations about the orbit, by central
    # differences of DOP853 solutions, has the multipliers of the perturbation system
    # (the complex-step Jacobian along q_e with its periodic mass, then Chebyshev).
    prm = RotorParameters(mu=0.3, p=1.12, omega_zeta=0.75, zeta_zeta=0.02, inertia="exact",
                          **options)  # fmt: skip
    state = trim(prm)
    controls = (state.theta0, state.theta1c, state.theta1s)

    def rhs(psi, y):
        theta = controls[0] + controls[1] * math.cos(psi) + controls[2] * math.sin(psi)
        q, dq = (y[0], y[1]), (y[2], y[3])
        r0 = np.array(residual(prm, q, dq, (0.0, 0.0), psi, theta, state.inflow))
        mass = np.column_stack(
            [np.array(residual(prm, q, dq, e, psi, theta, state.inflow)) - r0
             for e in ((1.0, 0.0), (0.0, 1.0))]
        )  # fmt: skip
        return np.concatenate([y[2:], np.linalg.solve(mass, -r0)])

    (b, z), (db, dz), _ = state.orbit.states(np.array([0.0]))
    y0 = np.array([b[0], z[0], db[0], dz[0]])
    h = 1e-5
    columns = []
    for j in range(4):
        ends = [
            solve_ivp(rhs, (0.0, TWO_PI), y0 + s * h * np.eye(4)[j], method="DOP853",
                      rtol=1e-13, atol=1e-14).y[:, -1]
            for s in (1.0, -1.0)
        ]  # fmt: skip
        columns.append((ends[0] - ends[1]) / (2 * h))
    monodromy = np.column_stack(columns)
    want = np.sort_complex(np.linalg.eigvals(monodromy))
    got = np.sort_complex(_nu(prm, state, tol=1e-12).multipliers)
    assert np.allclose(got, want, rtol=0, atol=1e-7)
