"""Shifted Chebyshev operational matrices and expansions (rotorstab.floquet.chebyshev)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.polynomial import chebyshev as npcheb

from rotorstab.floquet.chebyshev import (
    bessel_terms,
    chebyshev_interpolate,
    endpoint_weights,
    fourier_coefficients,
    integrate,
    integration_matrix,
    product_matrices,
    product_operator,
    trig_coefficients,
)


@pytest.mark.parametrize("q", [1, 2, 3, 9, 30])
def test_integration_matrix_matches_numpy_chebint(q):
    # Independent value: numpy's chebint with lower bound x = -1 and scale dτ/dx = 1/2.
    expected = np.zeros((q, q))
    for j in range(q):
        e = np.zeros(q)
        e[j] = 1.0
        expected[:, j] = npcheb.chebint(e, lbnd=-1, scl=0.5)[:q]
    np.testing.assert_allclose(integration_matrix(q), expected, atol=1e-15)
    x = np.random.default_rng(0).normal(size=(2, q, 3))
    np.testing.assert_allclose(integrate(x), expected @ x, atol=1e-14)


def test_integration_matrix_first_rows_as_printed_by_wu_and_sinha():
    # Wu & Sinha (1994), Appendix: rows of G^T begin 1/2 1/2 | -1/8 0 1/8 | -1/6 -1/4 0 1/12.
    G = integration_matrix(5).T
    np.testing.assert_allclose(G[0, :2], [0.5, 0.5])
    np.testing.assert_allclose(G[1, :3], [-1 / 8, 0, 1 / 8])
    np.testing.assert_allclose(G[2, :4], [-1 / 6, -1 / 4, 0, 1 / 12])


@pytest.mark.parametrize("q", [1, 2, 5, 17])
def test_product_matrix_matches_numpy_chebmul(q):
    # Independent value: numpy's chebmul truncated to q terms (the product is the same
    # in the shifted basis, which is an affine change of variable).
    rng = np.random.default_rng(q)
    d = rng.normal(size=2 * q - 1)
    a = rng.normal(size=q)
    np.testing.assert_allclose(product_matrices(d, q) @ a, npcheb.chebmul(d, a)[:q], atol=1e-13)


def test_product_matrix_entries_as_in_wu_and_sinha():
    # Wu & Sinha (1994), Appendix: Q(d) = [[d0, d1/2, d2/2, …], [d1, d0 + d2/2, (d1+d3)/2, …], …].
    d = np.arange(1.0, 8.0)  # d0 … d6
    Q = product_matrices(d, 4)
    assert Q[0, 0] == 1 and Q[0, 1] == 1.0 and Q[0, 2] == 1.5
    assert Q[1, 0] == 2 and Q[1, 1] == 1 + 3 / 2 and Q[1, 2] == (2 + 4) / 2
    assert Q[3, 3] == 1 + 7 / 2


def test_product_operator_is_the_block_assembly():
    # Independent value: block (i, j) built one by one with product_matrices.
    rng = np.random.default_rng(3)
    q, n, p = 6, 2, 3
    d = rng.normal(size=(n, p, 2 * q - 1))
    big = product_operator(d, q)
    for i in range(n):
        for j in range(p):
            np.testing.assert_allclose(
                big[i * q : (i + 1) * q, j * q : (j + 1) * q], product_matrices(d[i, j], q)
            )


@pytest.mark.parametrize("theta", [0.0, 0.3, 3.3, 25.0])
def test_trig_coefficients_reproduce_cos_and_sin(theta):
    # Independent value: numpy's cos and sin at sample points.
    c, s = trig_coefficients(80, theta)
    x = np.linspace(-1, 1, 41)
    np.testing.assert_allclose(npcheb.chebval(x, c), np.cos(theta * x), atol=1e-14)
    np.testing.assert_allclose(npcheb.chebval(x, s), np.sin(theta * x), atol=1e-14)


def test_fourier_coefficients_on_shifted_intervals():
    # Independent value: the series evaluated directly at t = t0 + h (x + 1) / 2.
    rng = np.random.default_rng(5)
    cos = rng.normal(size=(4, 2, 2))
    sin = rng.normal(size=(4, 2, 2))
    sin[0] = 0
    omega, h = 1.3, 0.9
    starts = np.array([0.0, 0.9, 2.5])
    coef = fourier_coefficients(cos, sin, omega, starts, h, 40)
    x = np.linspace(-1, 1, 9)
    for j, t0 in enumerate(starts):
        t = t0 + h * (x + 1) / 2
        k = np.arange(4) * omega
        expected = np.einsum("tk,kab->tab", np.cos(np.outer(t, k)), cos) + np.einsum(
            "tk,kab->tab", np.sin(np.outer(t, k)), sin
        )
        got = np.moveaxis(npcheb.chebval(x, np.moveaxis(coef[j], -1, 0)), -1, 0)
        np.testing.assert_allclose(got, expected, atol=1e-13)


def test_interpolation_converges_to_machine_precision():
    # Independent value: exp(sin t) evaluated by numpy.
    def f(t):
        return np.exp(np.sin(3 * t))[:, None, None] * np.ones((1, 1, 2))

    coef = chebyshev_interpolate(f, np.array([0.0, 1.0]), 1.0)
    x = np.linspace(-1, 1, 13)
    for j in range(2):
        got = npcheb.chebval(x, coef[j, 0, 1])
        np.testing.assert_allclose(got, np.exp(np.sin(3 * (j + (x + 1) / 2))), atol=1e-14)


def test_endpoint_weights_integrate_polynomials():
    # Independent value: ∫₀¹ T*_k dτ = ½ ∫₋₁¹ T_k dx by numpy's chebint.
    q = 9
    w = endpoint_weights(q)
    for k in range(q):
        e = np.zeros(q)
        e[k] = 1
        assert w[k] == pytest.approx(0.5 * npcheb.chebval(1.0, npcheb.chebint(e, lbnd=-1)))


def test_bessel_terms_bounds_the_bessel_functions():
    # Independent value: scipy's jv at the returned order is below eps.
    import scipy.special

    for z in (0.5, 4.0, 30.0):
        k = bessel_terms(z, 1e-12)
        assert abs(scipy.special.jv(k, z)) < 1e-12
        assert k > z


@pytest.mark.parametrize("x", [0.0, 1e-8, 0.1, 1.0, 2.5, 10.0, 40.0, 150.0, -3.0])
@pytest.mark.parametrize("L", [1, 2, 20, 95])
def test_bessel_j_matches_scipy(L, x):
    # Independent value: scipy.special.jv (Amos/Cephes), to a few ulps of the largest.
    import scipy.special

    from rotorstab.floquet.chebyshev import bessel_j

    ref = scipy.special.jv(np.arange(L), x)
    assert np.max(np.abs(bessel_j(L, x) - ref)) <= 1e-14 * max(1.0, np.max(np.abs(ref)))
