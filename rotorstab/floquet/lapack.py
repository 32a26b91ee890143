"""LAPACK calls for the small dense problems of one transition matrix.

A transition matrix costs one linear solve of a hundred-odd rows and one 2n × 2n
eigenproblem; at these sizes numpy's general wrappers (stacking, copies into
Fortran order, error-state contexts) cost as much as the arithmetic. The calls here
go straight to LAPACK through :mod:`scipy.linalg.lapack`, on arrays laid out as it
wants them:

* :func:`solve_transposed` — ``dgesv`` on a matrix given as its C-ordered transpose
  (which *is* the matrix in Fortran order), factorized in place;
* :func:`eig_condition` — ``dgeev`` with left and right vectors, giving the
  eigenvalues and their condition numbers without inverting the eigenvector matrix.

scipy.linalg is imported on first use: it takes ~0.17 s, which sweep workers that
never call these (the batched single-blade path) should not pay.
"""

from __future__ import annotations

import math
from types import ModuleType

import numpy as np
from numpy.typing import NDArray

__all__ = ["eig_condition", "solve_transposed"]

Array = NDArray[np.float64]

_LAPACK: ModuleType | None = None


def _lapack() -> ModuleType:
    global _LAPACK
    if _LAPACK is None:
        from rotorstab.floquet.threads import scipy_linalg

        _LAPACK = scipy_linalg().lapack
    return _LAPACK


def solve_transposed(WT: Array, F: Array) -> Array:
    """X with W X = F, for W given as its C-contiguous transpose; WT is overwritten.

    Parameters
    ----------
    WT : ndarray, shape (N, N), C-contiguous
        Wᵀ (so that ``WT.T`` is W in Fortran order: no copy is made). Destroyed.
    F : ndarray, shape (N, r)
        Right-hand sides.

    Returns
    -------
    ndarray, shape (N, r), Fortran order
        The solution; all NaN when W is exactly singular (the callers test Φ for
        finiteness and report).
    """
    _, _, x, info = _lapack().dgesv(WT.T, F, overwrite_a=1, overwrite_b=0)
    if info != 0:
        x = np.full(F.shape, np.nan, order="F")
    return x


def eig_condition(phi: Array) -> tuple[NDArray[np.complex128], Array]:
    r"""Eigenvalues of a real matrix and their condition numbers.

    Parameters
    ----------
    phi : ndarray, shape (N, N)

    Returns
    -------
    lam : ndarray of complex, shape (N,)
        Eigenvalues, as LAPACK orders them (conjugate pairs adjacent, positive
        imaginary part first).
    kappa : ndarray, shape (N,)
        :math:`\kappa_i = \|u_i\|\|v_i\| / |u_i^H v_i|` for the left and right vectors
        u_i, v_i (the first-order sensitivity |δλ_i| ≤ κ_i ‖δΦ‖₂); ``inf`` for a
        defective eigenvalue, and all ``inf`` if LAPACK fails.
    """
    # Scaled by a power of two (exact): for ‖Φ‖ below ~1e-139 dgeev's eigenvalues are
    # wrong (seen with scipy 1.17's OpenBLAS; a strongly decaying system's Φ is that
    # small). The condition numbers do not depend on the scale.
    scale = _scale_of(phi)
    wr, wi, vl, vr, info = _lapack().dgeev(phi / scale if scale != 1.0 else phi)
    lam = (wr + 1j * wi) * scale
    if info != 0:
        return np.full(phi.shape[0], np.nan + 0j), np.full(phi.shape[0], np.inf)
    # Vectors are stored real: a pair j, j+1 (wi[j] > 0) holds x_j = x' + i x'' as
    # columns j (x') and j+1 (x''), and x_{j+1} = conj(x_j); each x is scaled to unit
    # 2-norm, so κ = 1/|uᴴv|. With u = c + i d, v = a + i b,
    # uᴴv = (c·a + d·b) + i (c·b − d·a): entries of the Gram matrix vlᵀ vr.
    gram = vl.T @ vr
    re = gram.diagonal().copy()
    im = np.zeros_like(re)
    j = np.flatnonzero(wi > 0.0)
    if j.size:
        re[j] += re[j + 1]
        re[j + 1] = re[j]
        im[j] = gram[j, j + 1] - gram[j + 1, j]
        im[j + 1] = im[j]
    with np.errstate(divide="ignore"):
        kappa = 1.0 / np.hypot(re, im)
    return lam, kappa


def eigenvalues(phi: Array) -> NDArray[np.complex128]:
    """Eigenvalues of a real matrix, computed on it scaled by a power of two (as above)."""
    scale = _scale_of(phi)
    if scale == 1.0:
        return np.linalg.eigvals(phi)
    return np.linalg.eigvals(phi / scale) * scale


def _scale_of(phi: Array) -> float:
    """1, or a power of two near max |Φ| when that is beyond 1e±100 (exact to divide by)."""
    top = float(np.abs(phi).max()) if phi.size else 0.0
    if not (top > 0 and math.isfinite(top)) or 1e-100 < top < 1e100:
        return 1.0
    return 2.0 ** round(math.log2(top))
