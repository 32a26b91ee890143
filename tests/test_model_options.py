"""The model options (docs/model-options.md) against independent values.

- a symbolic derivation (sympy) of the exact-inertia Lagrange equations from the
  blade's kinetic energy, and of the whole residual (inertia, precone, elastic
  coupling, kinematic couplings, damping, aerodynamics integrated over the span) and
  its Jacobian (M, C, K) for both hinge sequences;
- the elastic-coupling springs as hub and blade flexibilities in series;
- options off = the baseline; R = 0 and K_P = 0 invariances; the isotropic rotor,
  for which R changes nothing; exact vs second-degree inertia agreeing to O(β³).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rotorstab import floquet
from rotorstab.model import RotorParameters, build_system, trim
from rotorstab.model.aerodynamics import residual
from rotorstab.model.options import inertia_terms, spring_moments
from rotorstab.model.orbit import Orbit
from rotorstab.model.perturbation import blade_jacobians
from rotorstab.model.trim import TrimState

sp = pytest.importorskip("sympy")

HINGES = ("flap-lag", "lag-flap")


def _lagrange_inertia(hinge: str):
    """I_β, I_ζ = d/dt ∂T/∂q' − ∂T/∂q of T = ½|ė + ẑ × e|², as sympy expressions."""
    t = sp.symbols("t")
    b, z = sp.Function("b")(t), sp.Function("z")(t)
    cb, sb, cz, sz = sp.cos(b), sp.sin(b), sp.cos(z), sp.sin(z)
    if hinge == "flap-lag":
        e = sp.Matrix([cb * cz, sz, sb * cz])
    else:
        e = sp.Matrix([cb * cz, cb * sz, sb])
    v = e.diff(t) + sp.Matrix([0, 0, 1]).cross(e)
    kinetic = (v.T * v)[0] / 2
    terms = [sp.diff(kinetic.diff(q.diff(t)), t) - kinetic.diff(q) for q in (b, z)]
    # Replace the functions by plain symbols for evaluation.
    s = sp.symbols("beta zeta dbeta dzeta ddbeta ddzeta")
    subs = {b.diff(t, 2): s[4], z.diff(t, 2): s[5]}
    subs2 = {b.diff(t): s[2], z.diff(t): s[3]}
    subs3 = {b: s[0], z: s[1]}
    return s, [term.subs(subs).subs(subs2).subs(subs3) for term in terms]


def _symbolic_residual(hinge: str, prm: RotorParameters):
    """The whole residual R(q, q', q'', ψ) of the model in sympy, span integrals exact."""
    s, inertia = _lagrange_inertia(hinge)
    beta, zeta, dbeta, dzeta = s[:4]
    psi, r = sp.symbols("psi r")
    mu, lam = sp.Rational(prm.mu).limit_denominator(10**9), sp.Symbol("lam")
    th0, th1c, th1s = sp.symbols("th0 th1c th1s")
    theta = th0 + th1c * sp.cos(psi) + th1s * sp.sin(psi) - prm.kp_beta * beta - prm.kp_zeta * zeta
    cb, sb, cz, sz = sp.cos(beta), sp.sin(beta), sp.cos(zeta), sp.sin(zeta)
    cp, spsi = sp.cos(psi), sp.sin(psi)
    if hinge == "flap-lag":
        ut = r * dzeta + r * cb + mu * cp * cb * sz + mu * spsi * cz + lam * sb * sz
        up = r * dbeta * cz + r * sb * sz + mu * cp * sb - lam * cb
    else:
        ut = r * dzeta * cb + r * cb + mu * cp * sz + mu * spsi * cz
        up = r * dbeta + mu * cp * sb * cz - lam * cb - mu * spsi * sb * sz
    d = prm.cd0 / (2 * math.pi)
    fz = ut * (theta * ut - up) + d * ut * up
    fy = -(up * (theta * ut - up) + d * ut**2)
    iz = sp.integrate(sp.expand(r * fz), (r, 0, 1))
    iy = sp.integrate(sp.expand(r * fy), (r, 0, 1))
    g = prm.gamma / 2
    m_beta, m_zeta = (g * cz * iz, g * iy) if hinge == "flap-lag" else (g * iz, g * cb * iy)
    wb2, wz2, big_r = prm.p**2 - 1, prm.omega_zeta**2, prm.elastic_coupling
    diff = wz2 - wb2
    st, ct = sp.sin(theta), sp.cos(theta)
    delta = 1 + big_r * (1 - big_r) * diff**2 * st**2 / (wz2 * wb2)
    kbb = (wb2 + big_r * diff * st**2) / delta
    kzz = (wz2 - big_r * diff * st**2) / delta
    kbz = big_r * diff * st * ct / delta
    flap = beta - prm.precone
    r_beta = inertia[0] + 2 * prm.zeta_beta * prm.p * dbeta + kbb * flap + kbz * zeta - m_beta
    r_zeta = (
        inertia[1] + 2 * prm.zeta_zeta * prm.omega_zeta * dzeta + kbz * flap + kzz * zeta - m_zeta
    )
    return s, (psi, lam, th0, th1c, th1s), [r_beta, r_zeta]


@pytest.mark.parametrize("hinge", HINGES)
def test_exact_inertia_is_lagrange(hinge):
    s, terms = _lagrange_inertia(hinge)
    rng = np.random.default_rng(3)
    prm = RotorParameters(hinge=hinge, inertia="exact")
    for _ in range(5):
        x = rng.uniform(-0.7, 0.7, 6)
        want = [float(term.subs(dict(zip(s, x, strict=True)))) for term in terms]
        got = inertia_terms(prm, (x[0], x[1]), (x[2], x[3]), (x[4], x[5]))
        assert np.allclose(got, want, rtol=0, atol=1e-14)


@pytest.mark.slow  # sympy integrates and differentiates the whole residual: ~15 s each
@pytest.mark.parametrize("hinge", HINGES)
def test_residual_and_jacobian_match_symbolic_derivation(hinge):
    prm = RotorParameters(
        hinge=hinge, inertia="exact", precone=0.04, kp_beta=0.4, kp_zeta=-0.3,
        elastic_coupling=0.6, p=1.15, omega_zeta=0.8, mu=0.35, zeta_beta=0.02, zeta_zeta=0.03,
    )  # fmt: skip
    s, (psi, lam, th0, th1c, th1s), r_sym = _symbolic_residual(hinge, prm)
    controls = (0.21, 0.05, -0.12)
    inflow = -0.03
    # A state with every rate non-zero: an orbit with one harmonic.
    orbit = Orbit(
        cos=np.array([[0.08, -0.02], [0.03, 0.015]]), sin=np.array([[0.0, 0.0], [-0.02, 0.01]])
    )
    state = TrimState(*controls, beta0=0.08, zeta0=-0.02, inflow=inflow, orbit=orbit)
    angles = np.array([0.3, 2.1, 4.4])
    m_num, c_num, k_num = blade_jacobians(prm, state, angles)
    q, dq, ddq = orbit.states(angles)
    x_all = s  # beta, zeta, dbeta, dzeta, ddbeta, ddzeta
    symbols = (*x_all, psi, lam, th0, th1c, th1s)
    jac = sp.lambdify(symbols, sp.Matrix(r_sym).jacobian(sp.Matrix(x_all)).tolist(), "math")
    res = sp.lambdify(symbols, r_sym, "math")
    for n, angle in enumerate(angles):
        here = (q[0][n], q[1][n], dq[0][n], dq[1][n], ddq[0][n], ddq[1][n])
        args = (*map(float, here), float(angle), inflow, *controls)
        want = np.array(jac(*args), dtype=float)
        assert np.allclose(k_num[n], want[:, 0:2], rtol=0, atol=1e-12)
        assert np.allclose(c_num[n], want[:, 2:4], rtol=0, atol=1e-12)
        assert np.allclose(m_num[n], want[:, 4:6], rtol=0, atol=1e-12)
        theta_c = controls[0] + controls[1] * math.cos(angle) + controls[2] * math.sin(angle)
        got = residual(prm, here[0:2], here[2:4], here[4:6], angle, theta_c, inflow)
        assert np.allclose(got, res(*args), rtol=0, atol=1e-13)
    # M is not the identity: exact inertia makes it depend on the blade angles.
    assert np.max(np.abs(m_num - np.eye(2))) > 1e-4


def test_elastic_coupling_is_hub_and_blade_flexibility_in_series():
    # Ormiston & Hodges (1972): flexibility F = (1 − R) F_hub + R Q F_blade Qᵀ with the
    # blade springs rotated by the pitch; the model's K_ββ, K_βζ, K_ζζ are F⁻¹.
    rng = np.random.default_rng(5)
    for _ in range(6):
        p, wz = rng.uniform(1.05, 1.5), rng.uniform(0.3, 1.6)
        big_r, theta = rng.uniform(0, 1), rng.uniform(-0.8, 0.8)
        prm = RotorParameters(p=p, omega_zeta=wz, elastic_coupling=big_r)
        col_b = spring_moments(prm, 1.0, 0.0, theta)
        col_z = spring_moments(prm, 0.0, 1.0, theta)
        k = np.array([[col_b[0], col_z[0]], [col_b[1], col_z[1]]])
        f_diag = np.diag([1 / (p * p - 1), 1 / wz**2])
        c, s = math.cos(theta), math.sin(theta)
        rot = np.array([[c, s], [-s, c]])
        want = np.linalg.inv((1 - big_r) * f_diag + big_r * rot @ f_diag @ rot.T)
        assert np.allclose(k, want, rtol=1e-13, atol=0)


def _baseline_residual(prm, q, dq, ddq, psi, theta, lam):
    """The model's baseline residual, written out here (second-degree inertia)."""
    from rotorstab.model.aerodynamics import aerodynamic_moments

    m_b, m_z = aerodynamic_moments(prm, *q, *dq, psi, theta, lam)
    r_b = ddq[0] + 2 * prm.zeta_beta * prm.p * dq[0] + prm.p**2 * q[0] + 2 * q[0] * dq[1]
    r_z = ddq[1] + 2 * prm.zeta_zeta * prm.omega_zeta * dq[1] + prm.omega_zeta**2 * q[1]
    return r_b - m_b, r_z - 2 * q[0] * dq[0] - m_z


@pytest.mark.parametrize("hinge", HINGES)
def test_options_off_is_the_baseline(hinge):
    rng = np.random.default_rng(11)
    x = rng.uniform(-0.3, 0.3, (6, 40))
    psi = rng.uniform(0, 2 * math.pi, 40)
    off = RotorParameters(hinge=hinge, zeta_beta=0.01)
    # Every option explicitly at its off value: the same residual, to the bit ...
    explicit = RotorParameters(
        hinge=hinge, zeta_beta=0.01, precone=0.0, kp_beta=0.0, kp_zeta=0.0,
        elastic_coupling=0.0, inertia="second-degree", trim="moment",
    )  # fmt: skip
    args = ((x[0], x[1]), (x[2], x[3]), (x[4], x[5]), psi, 0.2 + 0.1 * np.cos(psi), -0.02)
    base = _baseline_residual(off, *args)
    assert np.array_equal(residual(off, *args), base)
    assert np.array_equal(residual(explicit, *args), base)
    # ... and the general form I + S with the options at zero is the same equation.
    i_b, i_z = inertia_terms(off, *args[:3])
    s_b, s_z = spring_moments(off, x[0], x[1], args[4])
    p2, wz2 = off.p**2, off.omega_zeta**2
    assert np.allclose(i_b + s_b, x[4] + p2 * x[0] + 2 * x[0] * x[3], rtol=0, atol=1e-15)
    assert np.allclose(i_z + s_z, x[5] + wz2 * x[1] - 2 * x[0] * x[2], rtol=0, atol=1e-15)


def _max_nu(prm, full_mbc=False, tol=1e-11):
    state = trim(prm)
    return state, floquet(build_system(prm, state, full_mbc=full_mbc), "cheb", tol=tol)


def test_isotropic_springs_make_elastic_coupling_irrelevant():
    # ω_β0 = ω_ζ0 (p² − 1 = ω_ζ²): the springs are isotropic, rotating them changes
    # nothing, so R must not change the trim or the exponents.
    p = 1.15
    base = RotorParameters(p=p, omega_zeta=math.sqrt(p * p - 1), mu=0.3)
    s0, r0 = _max_nu(base)
    for big_r in (0.3, 1.0):
        s1, r1 = _max_nu(base.replace(elastic_coupling=big_r))
        assert np.allclose(s1.unknowns, s0.unknowns, rtol=0, atol=1e-12)
        assert r1.max_real_exponent == pytest.approx(r0.max_real_exponent, abs=1e-10)


@pytest.mark.parametrize("key", ["elastic_coupling", "kp_beta", "kp_zeta", "precone"])
def test_options_tend_to_the_baseline(key):
    # R, K_P, β_pc → 0 through the general code path (pitch-dependent springs on 64
    # azimuths, coupled pitch, the general trim equations) reach the baseline's numbers:
    # the difference is linear in the option, 1e-9 of an O(1) effect.
    base = RotorParameters(mu=0.3, hinge="lag-flap", p=1.1, omega_zeta=0.8)
    s0, r0 = _max_nu(base)
    s1, r1 = _max_nu(base.replace(**{key: 1e-9}))
    assert np.allclose(s1.unknowns, s0.unknowns, rtol=0, atol=1e-8)
    assert r1.max_real_exponent == pytest.approx(r0.max_real_exponent, abs=1e-8)
    # ... while a finite value changes them: the option is not ignored.
    s2, _ = _max_nu(base.replace(**{key: 0.2}))
    assert np.max(np.abs(s2.unknowns - s0.unknowns)) > 1e-4


def test_pitch_flap_coupling_is_a_collective_shift_in_hover():
    # In hover with a constant trim, K_Pβ only shifts the pitch by −K_Pβ β₀: the trim
    # with coupling has θ₀ larger by exactly K_Pβ β₀ and the same β₀, ζ₀, λ.
    base = RotorParameters(mu=0.0, p=1.1, omega_zeta=0.7)
    s0 = trim(base)
    s1 = trim(base.replace(kp_beta=0.5))
    assert s1.beta0 == pytest.approx(s0.beta0, abs=1e-12)
    assert s1.zeta0 == pytest.approx(s0.zeta0, abs=1e-12)
    assert s1.theta0 - 0.5 * s1.beta0 == pytest.approx(s0.theta0, abs=1e-12)


@pytest.mark.parametrize("hinge", HINGES)
def test_exact_and_second_degree_inertia_agree_to_third_order(hinge):
    rng = np.random.default_rng(2)
    unit = rng.uniform(-1, 1, (6, 20))
    second = RotorParameters(hinge=hinge)
    exact = second.replace(inertia="exact")
    gaps = []
    for eps in (0.02, 0.01):
        x = eps * unit
        args = ((x[0], x[1]), (x[2], x[3]), (x[4], x[5]))
        gaps.append(np.max(np.abs(np.subtract(inertia_terms(exact, *args),
                                              inertia_terms(second, *args)))))  # fmt: skip
    # Halving the angles and rates divides the difference by 2³.
    assert 7.0 < gaps[0] / gaps[1] < 9.0
    # And the trims agree to O(β₀³) at a small-coning point.
    small = RotorParameters(hinge=hinge, ct_sigma=0.05, mu=0.2)
    s2, s3 = trim(small), trim(small.replace(inertia="exact"))
    assert abs(s3.beta0 - s2.beta0) < 2 * abs(s2.beta0) ** 3
