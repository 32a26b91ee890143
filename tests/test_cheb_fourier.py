"""The harmonic-by-harmonic assembly (floquet.cheb_fourier) and its LAPACK calls."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from threadpoolctl import threadpool_info

from rotorstab.floquet import PeriodicSystem, floquet, single_threaded_blas
from rotorstab.floquet.cheb_fourier import FourierDirect, FourierStateSpace
from rotorstab.floquet.cheb_solve import chain, direct_solve, state_space_solve
from rotorstab.floquet.chebyshev import fourier_coefficients
from rotorstab.floquet.fourier import FourierSeries
from rotorstab.floquet.lapack import eig_condition, solve_transposed


def _series(rng, n, harmonics, scale=1.0, base=None):
    """(cos, sin) with the given harmonic numbers non-zero (others exactly zero)."""
    top = max(harmonics, default=0)
    cos = np.zeros((top + 1, n, n))
    sin = np.zeros((top + 1, n, n))
    cos[0] = base if base is not None else scale * rng.normal(size=(n, n))
    for k in harmonics:
        cos[k] = scale * rng.normal(size=(n, n)) / (1 + k)
        sin[k] = scale * rng.normal(size=(n, n)) / (1 + k)
    return cos, sin


def _values(cos, sin, omega, t):
    k = np.arange(cos.shape[0]) * omega
    return np.tensordot(np.cos(np.outer(t, k)), cos, 1) + np.tensordot(
        np.sin(np.outer(t, k)), sin, 1
    )


def _derivative(cos, sin, omega):
    k = (np.arange(cos.shape[0]) * omega)[:, None, None]
    return k * sin, -k * cos


def _entrywise_direct(mass, damping, stiffness, omega, t_end, q, m):
    """Independent assembly: every entry expanded on its own (cheb_solve.direct_solve)."""
    H = max(p[0].shape[0] for p in (mass, damping, stiffness))

    def pad(a):
        out = np.zeros((H, *a.shape[1:]))
        out[: a.shape[0]] = a
        return out

    mc, ms = map(pad, mass)
    cc, cs = map(pad, damping)
    kc, ks = map(pad, stiffness)
    m1 = _derivative(mc, ms, omega)
    m2 = _derivative(*m1, omega)
    c1 = _derivative(cc, cs, omega)
    pc, ps = cc - 2 * m1[0], cs - 2 * m1[1]
    rc, rs = m2[0] - c1[0] + kc, m2[1] - c1[1] + ks
    h = t_end / m
    starts = np.arange(m) * h
    L = 2 * q - 1
    Mc = fourier_coefficients(mc, ms, omega, starts, h, L)
    Pc = fourier_coefficients(pc, ps, omega, starts, h, L)
    Rc = fourier_coefficients(rc, rs, omega, starts, h, L)
    grid = np.arange(m + 1) * h
    M, Mp, C = (_values(*x, omega, grid) for x in ((mc, ms), m1, (cc, cs)))
    return direct_solve(Mc, Pc, Rc, (M[:-1], Mp[:-1], C[:-1]), (M[1:], Mp[1:], C[1:]), h, q)


CASES = {
    # name: (n, mass harmonics or None for unit mass, damping, stiffness harmonics)
    "unit mass, one harmonic": (3, None, [2], [2]),
    "unit mass, unequal harmonics": (2, None, [], [1, 3]),
    "periodic mass": (3, [1], [1, 2], [2]),
    "one dof": (1, None, [1], [1]),
}


@pytest.mark.parametrize("name", sorted(CASES))
@pytest.mark.parametrize(("q", "m"), [(9, 1), (14, 3)])
def test_direct_matches_the_entrywise_assembly(name, q, m):
    # Independent value: the same Chebyshev system built entry by entry from each
    # matrix entry's own expansion; the two must agree to rounding.
    n, mh, ch, kh = CASES[name]
    rng = np.random.default_rng(sum(map(ord, name)) + q)
    if mh is None:
        mass = (np.eye(n)[None], np.zeros((1, n, n)))
    else:
        mass = _series(rng, n, mh, scale=0.1, base=np.eye(n) * 2.0)
    damping = _series(rng, n, ch, scale=0.3)
    stiffness = _series(rng, n, kh, scale=1.0, base=np.eye(n) * 1.5)
    omega, t_end = 1.3, 2.0
    phis, alpha = FourierDirect(mass, damping, stiffness, omega).solve(t_end, q, m)
    ref_phis, ref_alpha = _entrywise_direct(mass, damping, stiffness, omega, t_end, q, m)
    np.testing.assert_allclose(phis, ref_phis, rtol=0, atol=1e-12 * np.abs(ref_phis).max())
    np.testing.assert_allclose(alpha, ref_alpha, rtol=0, atol=1e-12 * np.abs(ref_alpha).max())


@pytest.mark.parametrize(("q", "m"), [(10, 1), (12, 4)])
def test_state_space_matches_the_entrywise_assembly(q, m):
    rng = np.random.default_rng(q)
    cos, sin = _series(rng, 4, [1, 2], scale=0.5)
    omega, t_end = 2.0, 1.7
    phis, beta = FourierStateSpace(cos, sin, omega).solve(t_end, q, m)
    h = t_end / m
    A = fourier_coefficients(cos, sin, omega, np.arange(m) * h, h, 2 * q - 1)
    ref_phis, ref_beta = state_space_solve(A, h, q)
    np.testing.assert_allclose(phis, ref_phis, atol=1e-13)
    np.testing.assert_allclose(beta, ref_beta, atol=1e-13)


def test_direct_transition_solves_the_equation():
    # Independent value: y'' + C y' + K y = 0 integrated by DOP853 at rtol 1e-13.
    from scipy.integrate import solve_ivp

    rng = np.random.default_rng(5)
    n, omega, t_end = 2, 1.0, 2.5
    damping = _series(rng, n, [1], scale=0.2)
    stiffness = _series(rng, n, [1, 2], scale=0.5, base=np.diag([1.0, 2.0]))
    mass = (np.eye(n)[None], np.zeros((1, n, n)))
    phis, _ = FourierDirect(mass, damping, stiffness, omega).solve(t_end, 30, 2)

    def rhs(t, x):
        X = x.reshape(2 * n, 2 * n)
        C = _values(*damping, omega, np.array([t]))[0]
        K = _values(*stiffness, omega, np.array([t]))[0]
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-K, -C]])
        return (A @ X).ravel()

    sol = solve_ivp(rhs, (0, t_end), np.eye(2 * n).ravel(), "DOP853", rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(chain(phis), sol.y[:, -1].reshape(2 * n, 2 * n), atol=1e-10)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_eig_condition_matches_numpy(seed):
    # Independent value: κ_i = ‖v_i‖ ‖w_i‖ with V from numpy.linalg.eig and W = V⁻¹.
    A = np.random.default_rng(seed).normal(size=(9, 9))
    lam, kappa = eig_condition(A)
    ref, V = np.linalg.eig(A)
    ref_kappa = np.linalg.norm(V, axis=0) * np.linalg.norm(np.linalg.inv(V), axis=1)
    order, ref_order = np.lexsort((lam.imag, lam.real)), np.lexsort((ref.imag, ref.real))
    np.testing.assert_allclose(lam[order], ref[ref_order], atol=1e-12)
    np.testing.assert_allclose(kappa[order], ref_kappa[ref_order], rtol=1e-10)


def test_eig_condition_of_normal_and_defective_matrices():
    # A rotation is normal: every κ = 1. A Jordan block is defective: κ huge or inf.
    c, s = math.cos(0.3), math.sin(0.3)
    _, kappa = eig_condition(np.array([[c, -s], [s, c]]))
    np.testing.assert_allclose(kappa, 1.0, atol=1e-12)
    _, kappa = eig_condition(np.array([[1.0, 1.0], [0.0, 1.0]]))
    assert np.all(kappa > 1e7)


def test_solve_transposed_and_a_singular_matrix():
    rng = np.random.default_rng(3)
    W = rng.normal(size=(6, 6)) + 6 * np.eye(6)
    F = rng.normal(size=(6, 2))
    X = solve_transposed(np.ascontiguousarray(W.T), F)
    np.testing.assert_allclose(W @ X, F, atol=1e-12)
    assert np.all(np.isnan(solve_transposed(np.zeros((3, 3)), np.ones((3, 1)))))


def test_singular_chebyshev_system_is_a_clear_error():
    from rotorstab.errors import ConvergenceError

    # x' = 4x on [0, 1] with two terms: W = I − 4G and G = [[1/2, −1/8], [1/2, 0]] has
    # the double eigenvalue 1/4, so W is exactly singular (all entries are binary).
    system = PeriodicSystem.from_first_order(np.array([[4.0]]), 1.0)
    with pytest.raises(ConvergenceError, match="could not be solved"):
        floquet(system, "cheb-ss", terms=2, subintervals=1, expm_constant=False, tol=1e-6)


def _damped_system(seed: int) -> PeriodicSystem:
    """y'' + C(t) y' + y = 0 with a random once-per-period damping (two dof)."""
    cos, sin = _series(np.random.default_rng(seed), 2, [1], scale=0.3, base=np.diag([0.2, 0.3]))
    damping = FourierSeries(cos=cos, sin=sin, period=2 * math.pi)
    return PeriodicSystem.from_fourier(2 * math.pi, damping=damping, stiffness=np.eye(2))


def test_preparations_are_kept_per_system_and_not_shared():
    system = _damped_system(0)
    calls = []
    assert system.prepared("x", lambda: calls.append(1) or 42) == 42
    assert system.prepared("x", lambda: calls.append(1) or 43) == 42
    assert calls == [1]

    def fail():
        raise ValueError("no")

    with pytest.raises(ValueError):
        system.prepared("y", fail)
    assert system.prepared("y", lambda: 7) == 7  # a failed build is not kept
    # A replaced system (other repeats) starts with no preparations of its own.
    other = dataclasses.replace(system, repeats=1)
    assert other.prepared("x", lambda: 5) == 5
    # And the kept preparations do not change results: a second call is identical.
    a = floquet(system, "cheb", tol=1e-10)
    b = floquet(system, "cheb", tol=1e-10)
    np.testing.assert_array_equal(a.ftm, b.ftm)


def test_a_system_with_preparations_pickles_and_copies_without_them():
    import copy
    import pickle

    system = _damped_system(1)
    before = floquet(system, "rk45", tol=1e-8)  # keeps a closure among the preparations
    floquet(system, "cheb", tol=1e-10)
    for other in (pickle.loads(pickle.dumps(system)), copy.deepcopy(system), copy.copy(system)):
        assert "_prepared" not in other.__dict__
        again = floquet(other, "rk45", tol=1e-8)
        np.testing.assert_array_equal(again.ftm, before.ftm)


def _blas_threads() -> list[int]:
    return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]


def test_single_threaded_blas_is_reentrant_and_restores():
    before = _blas_threads()
    with single_threaded_blas():
        assert all(t == 1 for t in _blas_threads())
        with single_threaded_blas():
            assert all(t == 1 for t in _blas_threads())
        assert all(t == 1 for t in _blas_threads())  # the inner exit keeps the limit
    assert _blas_threads() == before


def test_table_cache_is_bounded_by_bytes():
    from rotorstab.floquet.cheb_fourier import _TableCache

    cache = _TableCache(max_bytes=3 * 800)  # three arrays of 100 doubles
    built = []

    def build(k):
        built.append(k)
        return (np.full(100, float(k)),)

    for k in range(5):
        assert cache.get(k, lambda k=k: build(k))[0][0] == k
    assert cache.get(4, lambda: build(99))[0][0] == 4  # recent: kept
    assert cache.get(0, lambda: build(0))[0][0] == 0  # oldest: evicted, rebuilt
    assert built == [0, 1, 2, 3, 4, 0]
    (big,) = cache.get("big", lambda: (np.zeros(1000),))  # over the budget: not kept
    assert big.shape == (1000,) and "big" not in cache._items
