"""The Chebyshev systems of Wu & Sinha (1994) from coefficient expansions: array kernels.

:func:`state_space_solve` (seed eqs. 9-13) and :func:`direct_solve` (eqs. 1-5) assemble,
entry by entry, and solve the algebraic system of one or many subintervals (all initial
conditions as right-hand sides) from the Chebyshev coefficients of the matrix entries:
the path of callable coefficients and of the batched sweeps. Fourier coefficients have
the faster assembly of :mod:`rotorstab.floquet.cheb_fourier`. No accuracy control here:
see :mod:`rotorstab.floquet.cheb_control`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rotorstab.errors import FloquetInputError
from rotorstab.floquet.chebyshev import (
    endpoint_weights,
    integrate,
    product_operator,
)
from rotorstab.floquet.system import SINGULAR_CONDITION

__all__ = ["chain", "direct_solve", "initial_rhs", "solve_end_mass", "state_space_solve"]

Array = NDArray[np.float64]


def state_space_solve(A: Array, h: float, q: int) -> tuple[Array, Array]:
    """Transition matrices of x' = A(t) x over subintervals (seed eqs. 9-13).

    Parameters
    ----------
    A : ndarray, shape (m, N, N, L)
        Chebyshev coefficients of A(t0_j + hτ) on each of m subintervals, L ≥ 2q − 1
        for an exact truncated product (fewer are padded with zeros).
    h : float
        Subinterval length (time units).
    q : int
        Number of terms of the solution.

    Returns
    -------
    phi : ndarray, shape (m, N, N)
        Φ over each subinterval, from the identity at its start.
    beta : ndarray, shape (m, N, q, N)
        Solution coefficients: ``beta[j, i, k, c]`` is coefficient k of state i for
        the unit initial condition c.
    """
    m, N = A.shape[0], A.shape[1]
    size = N * q
    # (I ⊗ G) acts on the row coefficient index: view the rows as (state, q).
    W = integrate(product_operator(A, q).reshape(m, N, q, size)).reshape(m, size, size)
    W *= -h
    W[:, np.arange(size), np.arange(size)] += 1.0
    F = np.zeros((m, size, N))
    F[:, np.arange(N) * q, np.arange(N)] = 1.0
    beta = np.linalg.solve(W, F).reshape(m, N, q, N)
    return beta.sum(axis=2), beta


def direct_solve(
    Mc: Array,
    Pc: Array,
    Rc: Array,
    start: tuple[Array, Array, Array],
    end: tuple[Array, Array, Array],
    h: float,
    q: int,
) -> tuple[Array, Array]:
    r"""Transition matrices of M y'' + C y' + K y = 0 by the direct formulation.

    Solves :math:`[Q_M + h(I\otimes G)(Q_P + h(I\otimes G)Q_R)]\alpha = f` (seed eq. 5)
    with P = C − 2M' and R = M'' − C' + K, for the 2n unit initial conditions
    (y0, y0') at once, then evaluates y(t1) = Σ α_k and y'(t1) from eq. 2:
    :math:`M_1 y_1' = M_0 y_0' + (C_0 - M_0') y_0 + (M_1' - C_1) y_1
    - h\int_0^1 R y\,d\tau`.

    Parameters
    ----------
    Mc, Pc, Rc : ndarray, shape (m, n, n, L)
        Chebyshev coefficients of M, P and R on each subinterval.
    start, end : tuple of ndarray, each shape (m, n, n)
        (M, M', C) at the start and at the end of each subinterval.
    h : float
        Subinterval length.
    q : int
        Number of terms of y.

    Returns
    -------
    phi : ndarray, shape (m, 2n, 2n)
        Φ over each subinterval, state order (y, y').
    alpha : ndarray, shape (m, n, q, 2n)
        Coefficients of y for each unit initial condition.

    Raises
    ------
    FloquetInputError
        If M(t1) is singular.
    """
    m, n = Mc.shape[0], Mc.shape[1]
    M0, Mp0, C0 = start
    M1, Mp1, C1 = end
    size = n * q

    def rows(X: Array) -> Array:
        return X.reshape(m, n, q, size)

    QR = product_operator(Rc, q)
    W = integrate(rows(QR))
    W *= h
    W += rows(product_operator(Pc, q))
    W = integrate(W)
    W *= h
    if _is_unit_mass(Mc):
        # Q(I) is the identity: skip assembling it (a third of the product work).
        W = W.reshape(m, size, size)
        W[:, np.arange(size), np.arange(size)] += 1.0
    else:
        W += rows(product_operator(Mc, q))
    W = W.reshape(m, size, size)
    V, F = initial_rhs(M0, Mp0, C0, h, q)
    alpha = np.linalg.solve(W, F.reshape(m, n * q, 2 * n)).reshape(m, n, q, 2 * n)
    Y1 = alpha.sum(axis=2)
    # ∫₀¹ R y dτ = w · (Q_R α) per dof: contract the rows of Q_R with the weights.
    u = np.matmul(endpoint_weights(q), QR.reshape(m, n, q, size))  # (m, n, n q)
    Z = u @ alpha.reshape(m, size, 2 * n)
    Yd = solve_end_mass(M1, V + (Mp1 - C1) @ Y1 - h * Z)
    return np.concatenate([Y1, Yd], axis=1), alpha


def initial_rhs(M0: Array, Mp0: Array, C0: Array, h: float, q: int) -> tuple[Array, Array]:
    """The right-hand sides of eq. 5 for the 2n unit initial conditions (y0, y0').

    f = M0 y0 + (t − t0)(M0 y0' + (C0 − M0') y0), with t − t0 = h (T*_0 + T*_1)/2.

    Parameters
    ----------
    M0, Mp0, C0 : ndarray, shape (m, n, n)
        M, M' and C at the start of each subinterval.

    Returns
    -------
    V : ndarray, shape (m, n, 2n)
        [C0 − M0', M0]: the once-integrated equation's constant (eq. 2).
    F : ndarray, shape (m, n, q, 2n)
        f's Chebyshev coefficients, dof-major like the unknowns.
    """
    m, n = M0.shape[0], M0.shape[1]
    V = np.concatenate([C0 - Mp0, M0], axis=-1)
    F = np.zeros((m, n, q, 2 * n))
    F[:, :, 0, :] = 0.5 * h * V
    if q > 1:
        F[:, :, 1, :] = F[:, :, 0, :]
    F[:, :, 0, :n] += M0
    return V, F


def solve_end_mass(M1: Array, rhs: Array) -> Array:
    """M1⁻¹ rhs for a stack (m, n, n) of end masses (eq. 2 for y'(t1)).

    Raises
    ------
    FloquetInputError
        If an M1 is singular (1-norm condition number above SINGULAR_CONDITION).
    """
    try:
        inv = np.linalg.inv(M1)
    except np.linalg.LinAlgError:
        inv = np.full_like(M1, np.inf)
    # 1-norm condition number: as good a singularity test as the SVD, far cheaper.
    with np.errstate(invalid="ignore", over="ignore"):  # inf · 0 for a singular M1
        cond = np.abs(M1).sum(axis=1).max(axis=-1) * np.abs(inv).sum(axis=1).max(axis=-1)
    if not np.all(np.isfinite(cond)) or np.any(cond > SINGULAR_CONDITION):
        raise FloquetInputError(
            "the mass matrix is singular at the end of an interval (condition number "
            f"{np.max(cond):.3g}); y' cannot be recovered"
        )
    return inv @ rhs


def _is_unit_mass(Mc: Array) -> bool:
    """Whether Chebyshev coefficients (m, n, n, L) are those of the constant identity."""
    n = Mc.shape[1]
    return bool(np.all(Mc[..., 1:] == 0.0) and np.all(Mc[..., 0] == np.eye(n)[None]))


def chain(phis: Array) -> Array:
    """Φ over consecutive subintervals: Φ_m ⋯ Φ_1, from ``phis`` of shape (m, N, N)."""
    phi = phis[0]
    for p in phis[1:]:
        phi = p @ phi
    return phi
