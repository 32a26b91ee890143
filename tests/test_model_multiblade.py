"""Multi-blade coordinates (docs/model.md, "Multi-blade coordinates")."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from scipy.optimize import linear_sum_assignment

from rotorstab.floquet import floquet
from rotorstab.model import RotorParameters, blade_system, build_system, mbc_coordinates, trim
from rotorstab.model.multiblade import mbc_matrices, mbc_system, mbc_transform
from rotorstab.model.perturbation import blade_matrices

TWO_PI = 2 * math.pi


def _transition(system, t_end=TWO_PI):
    """Φ(t_end) by DOP853 at rtol = atol = 1e-12 directly on the state matrix."""
    n = system.state_dim

    def rhs(t, y):
        return (system.state_matrix(t) @ y.reshape(n, n)).ravel()

    sol = solve_ivp(rhs, (0.0, t_end), np.eye(n).ravel(), method="DOP853", rtol=1e-12, atol=1e-12)
    assert sol.success
    return sol.y[:, -1].reshape(n, n)


def _match(expected, actual):
    """Largest distance of an optimal one-to-one matching of two multisets."""
    cost = np.abs(np.subtract.outer(expected, actual))
    rows, cols = linear_sum_assignment(cost)
    return float(cost[rows, cols].max())


@pytest.mark.parametrize("blades", range(1, 9))
def test_transform_inverse_and_derivatives(blades):
    psi = np.random.default_rng(blades).uniform(0, TWO_PI, 4)
    lmat, dl, ddl, linv = mbc_transform(psi, blades)
    np.testing.assert_allclose(linv @ lmat, np.broadcast_to(np.eye(blades), lmat.shape), atol=1e-14)
    h = 1e-5  # central differences: error ~h² ≈ 1e-10 (times n² ≤ 9)
    lp, *_ = mbc_transform(psi + h, blades)
    lm, *_ = mbc_transform(psi - h, blades)
    np.testing.assert_allclose(dl, (lp - lm) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(ddl, (lp - 2 * lmat + lm) / h**2, atol=1e-4)
    # Blade 1 at ψ: row 0 is [1, cos ψ, sin ψ, …, (−1)^1].
    assert np.all(lmat[:, 0, 0] == 1.0)
    if blades % 2 == 0:
        np.testing.assert_array_equal(lmat[0, :, -1], (-1.0) ** np.arange(1, blades + 1))


def test_coordinate_names():
    assert mbc_coordinates(1) == ["beta0", "zeta0"]
    assert mbc_coordinates(2) == ["beta0", "zeta0", "beta_d", "zeta_d"]
    assert mbc_coordinates(3) == ["beta0", "zeta0", "beta1c", "zeta1c", "beta1s", "zeta1s"]
    assert len(mbc_coordinates(7)) == 14


# Σ_k exp(i m ψ_k) = b exp(i m ψ) if b | m, else 0; the differential column (−1)^k is
# −exp(i (b/2)(ψ_k − ψ)). Hence the nonrotating coefficients carry only harmonics that
# are multiples of b (odd b) or of b/2 (even b, from the differential–cyclic coupling).
EXPECTED_REPEATS = {2: 1, 3: 3, 4: 2, 5: 5, 6: 3}


@pytest.mark.parametrize("hinge", ["flap-lag", "lag-flap"])
@pytest.mark.parametrize("blades", sorted(EXPECTED_REPEATS))
def test_repeats_detected(hinge, blades):
    system = mbc_system(RotorParameters(blades=blades, hinge=hinge))
    assert system.repeats == EXPECTED_REPEATS[blades]
    assert system.n == 2 * blades


@pytest.mark.parametrize("blades", [2, 3, 4, 5, 6])
def test_series_equal_direct_transformation(blades):
    # The series equal L⁻¹(2L' + C_b L), L⁻¹(L'' + C_b L' + K_b L) built densely at
    # random ψ with explicit Kronecker products and block-diagonal blade matrices.
    params = RotorParameters(blades=blades, mu=0.35, hinge="flap-lag")
    state = trim(params)
    c_blade, k_blade = blade_matrices(params, state)
    c_nr, k_nr = mbc_matrices(params, state)
    eye2 = np.eye(2)
    for psi in np.random.default_rng(blades).uniform(0, TWO_PI, 4):
        lmat, dl, ddl, _ = (x[0] for x in mbc_transform([psi], blades))
        psi_k = psi + TWO_PI * np.arange(blades) / blades
        cb = np.zeros((2 * blades, 2 * blades))
        kb = np.zeros_like(cb)
        for k, pk in enumerate(psi_k):
            cb[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] = c_blade(pk)
            kb[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] = k_blade(pk)
        big_l, big_dl, big_ddl = (np.kron(x, eye2) for x in (lmat, dl, ddl))
        inv = np.linalg.inv(big_l)
        np.testing.assert_allclose(c_nr(psi), inv @ (2 * big_dl + cb @ big_l), atol=1e-13)
        np.testing.assert_allclose(
            k_nr(psi), inv @ (big_ddl + cb @ big_dl + kb @ big_l), atol=1e-13
        )


def _check_multipliers(blades, hinge, mu):
    params = RotorParameters(blades=blades, hinge=hinge, mu=mu, omega_zeta=0.7, p=1.1)
    state = trim(params)
    blade = np.linalg.eigvals(_transition(blade_system(params, state)))
    nonrotating = np.linalg.eigvals(_transition(mbc_system(params, state)))
    # docs/model.md: the single blade's multipliers, each repeated b times.
    assert _match(np.repeat(blade, blades), nonrotating) < 1e-9
    # The Floquet driver, integrating one sub-period and raising to `repeats`, agrees.
    result = floquet(mbc_system(params, state), "dop853", tol=1e-11)
    assert _match(np.repeat(blade, blades), result.multipliers) < 1e-8


@pytest.mark.parametrize("hinge", ["flap-lag", "lag-flap"])
@pytest.mark.parametrize("blades", [2, 3, 4, 5, 6])
def test_multipliers_repeat_blade_multipliers(blades, hinge):
    _check_multipliers(blades, hinge, 0.4)


@pytest.mark.parametrize("blades", [1, 2, 3, 4, 5, 6])
def test_hover_systems_are_constant_and_phi_is_expm(blades):
    params = RotorParameters(blades=blades, mu=0.0, omega_zeta=0.8)
    system = build_system(params)
    assert system.is_constant
    # A constant to rounding (not only by the series' harmonic detection).
    psi = np.random.default_rng(0).uniform(0, TWO_PI, 5)
    a = system.state_matrix(psi)
    np.testing.assert_allclose(a, np.broadcast_to(a[0], a.shape), rtol=0, atol=1e-14)
    phi = expm(TWO_PI * a[0])
    np.testing.assert_allclose(_transition(system), phi, rtol=0, atol=1e-9)
    # The nonrotating hover multipliers are the blade's, repeated b times.
    blade = np.linalg.eigvals(expm(TWO_PI * blade_system(params).state_matrix(0.0)))
    assert _match(np.repeat(blade, blades), np.linalg.eigvals(phi)) < 1e-10


def test_build_system_dispatch():
    params = RotorParameters(blades=3, mu=0.2)
    state = trim(params)
    assert build_system(params, state).n == 6
    assert build_system(params, state, full_mbc=False).n == 2
    assert build_system(params.replace(blades=1), state).n == 2
