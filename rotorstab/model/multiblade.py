"""Multi-blade coordinates (MBC) of b identical, uncoupled blades (docs/model.md; Wu & Sinha 1994).

Blade k = 1 … b sits at ψ_k = ψ + 2π(k − 1)/b. The rotating coordinates of all blades,
ordered q_rot = (β⁽¹⁾, ζ⁽¹⁾, β⁽²⁾, ζ⁽²⁾, …, β⁽ᵇ⁾, ζ⁽ᵇ⁾), are q_rot = (L(ψ) ⊗ I₂) Q, where
row k of L(ψ) is

    [1, cos ψ_k, sin ψ_k, cos 2ψ_k, sin 2ψ_k, …, cos mψ_k, sin mψ_k, (−1)^k],

m = ⌊(b − 1)/2⌋ and the last column only for even b. The nonrotating state is therefore

    Q = (β₀, ζ₀, β₁c, ζ₁c, β₁s, ζ₁s, …, β_mc, ζ_mc, β_ms, ζ_ms, β_d, ζ_d)

(collective, cyclic pairs, differential for even b; b = 1 gives the blade itself,
b = 2 collective and differential only). With C_b, K_b the block-diagonal blade matrices
the nonrotating equations are Q'' + C_NR Q' + K_NR Q = 0 with

    C_NR = L⁻¹(2L' + C_b L),   K_NR = L⁻¹(L'' + C_b L' + K_b L)   (each L ⊗ I₂).

With a blade mass matrix M_b (exact inertia) the formulas are M_NR = L⁻¹ M_b L,
C_NR = L⁻¹(2 M_b L' + C_b L), K_NR = L⁻¹(M_b L'' + C_b L' + K_b L) (docs/model-options.md); with
M_b = I they are the ones above, which are then used as written.

The columns of L are orthogonal, LᵀL = diag(b, b/2, …, b/2, b), so L⁻¹ is exact:
L⁻¹ = diag(1/b, 2/b, …, 2/b, 1/b) Lᵀ.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rotorstab.floquet.fourier import FourierSeries
from rotorstab.floquet.system import PeriodicSystem
from rotorstab.model.parameters import RotorParameters
from rotorstab.model.perturbation import blade_series, column_block, exact_series
from rotorstab.model.trim import TrimState, trim

__all__ = ["mbc_coordinates", "mbc_matrices", "mbc_series", "mbc_system", "mbc_transform"]

TWO_PI = 2.0 * math.pi


def mbc_coordinates(blades: int) -> list[str]:
    """Names of the nonrotating degrees of freedom, in the order of Q.

    >>> mbc_coordinates(4)
    ['beta0', 'zeta0', 'beta1c', 'zeta1c', 'beta1s', 'zeta1s', 'beta_d', 'zeta_d']
    """
    names = ["0"]
    for n in range(1, (blades - 1) // 2 + 1):
        names += [f"{n}c", f"{n}s"]
    if blades % 2 == 0:
        names.append("_d")
    return [f"{dof}{suffix}" for suffix in names for dof in ("beta", "zeta")]


def mbc_transform(
    psi: ArrayLike, blades: int
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The blade-coordinate matrix L(ψ), its derivatives and its inverse.

    Parameters
    ----------
    psi : array_like, shape (N,)
        Azimuth of blade 1 (rad).
    blades : int
        b ≥ 1.

    Returns
    -------
    L, dL, ddL, Linv : ndarray, shape (N, b, b)
        L(ψ), L'(ψ), L''(ψ) and L(ψ)⁻¹; rows are blades, columns coordinates.
    """
    psi = np.atleast_1d(np.asarray(psi, dtype=float))
    b = blades
    psi_k = psi[:, None] + TWO_PI * np.arange(b) / b
    shape = (psi.size, b, b)
    lmat, dl, ddl = np.zeros(shape), np.zeros(shape), np.zeros(shape)
    weight = np.empty(b)
    lmat[:, :, 0] = 1.0
    weight[0] = 1.0 / b
    for n in range(1, (b - 1) // 2 + 1):
        c, s = np.cos(n * psi_k), np.sin(n * psi_k)
        jc, js = 2 * n - 1, 2 * n
        lmat[:, :, jc], lmat[:, :, js] = c, s
        dl[:, :, jc], dl[:, :, js] = -n * s, n * c
        ddl[:, :, jc], ddl[:, :, js] = -n * n * c, -n * n * s
        weight[jc] = weight[js] = 2.0 / b
    if b % 2 == 0:
        lmat[:, :, b - 1] = (-1.0) ** np.arange(1, b + 1)
        weight[b - 1] = 1.0 / b
    linv = weight[None, :, None] * lmat.transpose(0, 2, 1)
    return lmat, dl, ddl, linv


def _kron_i2(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """X ⊗ I₂ for a stack X of shape (N, b, b) → (N, 2b, 2b)."""
    n, b, _ = x.shape
    out = np.zeros((n, b, 2, b, 2))
    out[:, :, 0, :, 0] = x
    out[:, :, 1, :, 1] = x
    return out.reshape(n, 2 * b, 2 * b)


def _sandwich(
    linv: NDArray[np.float64], blade: NDArray[np.float64], right: NDArray[np.float64]
) -> NDArray[np.float64]:
    """(L⁻¹ ⊗ I₂) blockdiag(blade_k) (R ⊗ I₂), shape (N, 2b, 2b).

    ``blade`` has shape (N, b, 2, 2): blade k's matrix at ψ_k.
    """
    n, b, _ = linv.shape
    # Sum over blades k as one batched matmul: (n, i, k) @ (n, k, x·y·j).
    scaled = blade[:, :, :, :, None] * right[:, :, None, None, :]
    out = (linv @ scaled.reshape(n, b, -1)).reshape(n, b, 2, 2, b)
    return out.transpose(0, 1, 2, 4, 3).reshape(n, 2 * b, 2 * b)


def mbc_matrices(
    params: RotorParameters,
    trim_state: TrimState,
    blade: tuple[FourierSeries, FourierSeries] | None = None,
) -> tuple[FourierSeries, FourierSeries]:
    """Nonrotating damping and stiffness C_NR(ψ), K_NR(ψ) as exact Fourier series.

    For unit blade mass (second-degree inertia); :func:`mbc_series` gives all three
    nonrotating matrices for any inertia.

    Parameters
    ----------
    params : RotorParameters
        The operating point; ``blades`` gives b.
    trim_state : TrimState
        The trim (the same for every blade).
    blade : (C, K) pair of FourierSeries, optional
        The blade matrices, computed by :func:`blade_matrices` when omitted.

    Returns
    -------
    C_NR, K_NR : FourierSeries
        Shape (2b, 2b), period 2π, in the coordinate order of :func:`mbc_coordinates`.
    """
    if blade is None:
        mass, c_blade, k_blade = blade_series(params, trim_state)
        if mass is not None:
            raise ValueError("mbc_matrices is for unit blade mass; use mbc_series")
    else:
        c_blade, k_blade = blade
    return _mbc(params.blades, None, c_blade, k_blade)[1:]


def mbc_series(
    params: RotorParameters, trim_state: TrimState
) -> tuple[FourierSeries | None, FourierSeries, FourierSeries]:
    """Nonrotating M_NR, C_NR, K_NR (M_NR None when the blade mass is the identity)."""
    return _mbc(params.blades, *blade_series(params, trim_state))


def _mbc(
    b: int, m_blade: FourierSeries | None, c_blade: FourierSeries, k_blade: FourierSeries
) -> tuple[FourierSeries | None, FourierSeries, FourierSeries]:
    n2 = 2 * b
    series = [c_blade, k_blade] + ([] if m_blade is None else [m_blade])

    def sample(psi: NDArray[np.float64]) -> NDArray[np.float64]:
        lmat, dl, ddl, linv = mbc_transform(psi, b)
        psi_k = (psi[:, None] + TWO_PI * np.arange(b) / b).ravel()
        ck = c_blade(psi_k).reshape(psi.size, b, 2, 2)
        kk = k_blade(psi_k).reshape(psi.size, b, 2, 2)
        if m_blade is None:
            c_nr = _kron_i2(2.0 * linv @ dl) + _sandwich(linv, ck, lmat)
            k_nr = _kron_i2(linv @ ddl) + _sandwich(linv, ck, dl) + _sandwich(linv, kk, lmat)
            return np.concatenate([c_nr, k_nr], axis=2)
        mk = m_blade(psi_k).reshape(psi.size, b, 2, 2)
        m_nr = _sandwich(linv, mk, lmat)
        c_nr = _sandwich(linv, mk, 2.0 * dl) + _sandwich(linv, ck, lmat)
        k_nr = _sandwich(linv, mk, ddl) + _sandwich(linv, ck, dl) + _sandwich(linv, kk, lmat)
        return np.concatenate([c_nr, k_nr, m_nr], axis=2)

    # Degree ≤ blade degree + 2·(highest harmonic of L); start with enough samples.
    degree = max(s.num_harmonics for s in series) + 2 * (b // 2)
    start = max(16, 1 << (4 * degree + 3).bit_length())
    both = exact_series(sample, start=start)
    mass = None if m_blade is None else column_block(both, slice(2 * n2, 3 * n2))
    return mass, column_block(both, slice(0, n2)), column_block(both, slice(n2, 2 * n2))


def mbc_system(params: RotorParameters, trim_state: TrimState | None = None) -> PeriodicSystem:
    """The nonrotating (multi-blade) perturbation system of b blades.

    Parameters
    ----------
    params : RotorParameters
        The operating point; ``blades`` = b ≥ 1 (b = 1 gives the blade system).
    trim_state : TrimState, optional
        Computed by :func:`~rotorstab.model.trim.trim` when omitted.

    Returns
    -------
    PeriodicSystem
        Second order, n = 2b, period 2π, mass the identity (M_NR with exact
        inertia), state (Q, Q') with Q ordered as in :func:`mbc_coordinates`.
        ``repeats`` is detected from the harmonics present (multiples of b/2 for
        even b, of b for odd b, in general).
    """
    if trim_state is None:
        trim_state = trim(params)
    mass, damping, stiffness = mbc_series(params, trim_state)
    n = 2 * params.blades
    return PeriodicSystem.from_fourier(
        TWO_PI, mass=np.eye(n) if mass is None else mass, damping=damping, stiffness=stiffness
    )
