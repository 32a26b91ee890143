r"""Floquet transition matrices by shifted Chebyshev expansions (Wu & Sinha 1994).

Two formulations, both reducing the differential equations over [0, t_end] to one
linear algebraic system per subinterval whose right-hand sides are all initial
conditions at once:

* **state space** (``cheb-ss``, seed section 2.2): x(τ) = x0 + h ∫₀^τ A x, with the
  entries of A(t) expanded in shifted Chebyshev series; in coefficient space
  :math:`W\beta = f` with :math:`W = I - h (I_N\otimes G) Q_A` (the seed's eq. 12 for
  an identity "A" matrix), and :math:`\Phi = \sum_k \beta_k` because
  :math:`T^*_k(1) = 1` (eq. 13). Needs M(t) invertible.
* **direct** (``cheb-direct``, seed section 2.1): M y'' + C y' + K y = 0 integrated
  twice, with integration by parts so that no derivative of y and no inverse of M
  appears inside the expansion (eqs. 1-5):

  .. math:: M y - 2\!\int\! M' y + \!\iint\! M'' y + \!\int\! C y - \!\iint\! C' y
            + \!\iint\! K y = M_0 y_0 + (t - t_0)\,(M_0 y_0' + (C_0 - M_0') y_0).

  Only n unknown functions per initial condition; y(t1) = Σ α_k, and y'(t1) follows
  from the once-integrated equation (eq. 2) evaluated at t1 — an n×n solve with
  M(t1) only.

The plain array functions :func:`state_space_solve`, :func:`direct_solve`,
:func:`fourier_state_transition` and :func:`fourier_direct_transition` hold all the
numerics (for reuse by batched sweeps); the method classes add accuracy control.

Accuracy control
----------------
Each resolution (q terms on m equal subintervals) is solved twice: with q and with a
comparison q − Δ (Δ even, about q/6; after a refinement the previous solution serves
as the comparison at no cost). The estimate is the larger of (a) the largest change of
the real exponents ln|λ_i|/t_end between the two (resolved multipliers only,
|λ_i| ≥ √eps max|λ|) and (b) ‖Φ_q − Φ_{q−Δ}‖_F / (‖Φ_q‖_F t_end), which also sees
errors that move multipliers along |λ| = const (a Mathieu double multiplier splitting
into a complex pair). That is the error of the coarser solution; the q solution is
credited with the observed decay of its Chebyshev coefficients over Δ terms, at most a
factor 10. q starts from a Bessel-function estimate of the bandwidth of the solution
(spectral radius of the mean state matrix plus the highest harmonic) and is raised,
using the coefficient decay rate, until the estimate is below ``SAFETY * tol``, or the
coefficients reach the rounding floor. When not given, the number of subintervals is
chosen by a fitted run-time model (LU + assembly + per-interval overhead).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from rotorstab.errors import ConvergenceError, FloquetInputError
from rotorstab.floquet.base import FloquetMethod, Transition
from rotorstab.floquet.chebyshev import (
    bessel_terms,
    chebyshev_interpolate,
    endpoint_weights,
    fourier_coefficients,
    integrate,
    product_operator,
)
from rotorstab.floquet.system import SINGULAR_CONDITION, PeriodicSystem

__all__ = [
    "ChebAuto",
    "ChebDirect",
    "ChebStateSpace",
    "direct_solve",
    "fourier_direct_transition",
    "fourier_state_transition",
    "state_space_solve",
]

Array = NDArray[np.float64]

#: The estimated exponent error is driven below SAFETY * tol (the estimate itself is
#: conservative: it credits the better solution with at most a factor 10).
SAFETY = 0.5
_EPS = float(np.finfo(float).eps)
#: Largest q tried on one subinterval before the interval is split instead.
_MAX_TERMS = 160
_MIN_TERMS = 6
_MAX_ITER = 12
#: Exponents of multipliers below this fraction of the largest are not controlled
#: (their absolute accuracy is limited by rounding for every method).
_RESOLVED = math.sqrt(_EPS)


# ---------------------------------------------------------------- array kernels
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
    V = np.concatenate([C0 - Mp0, M0], axis=-1)  # (m, n, 2n)
    F = np.zeros((m, n, q, 2 * n))
    F[:, :, 0, :n] = M0
    F[:, :, 0, :] += 0.5 * h * V
    if q > 1:
        F[:, :, 1, :] = 0.5 * h * V
    alpha = np.linalg.solve(W, F.reshape(m, n * q, 2 * n)).reshape(m, n, q, 2 * n)
    Y1 = alpha.sum(axis=2)
    # ∫₀¹ R y dτ = w · (Q_R α) per dof: contract the rows of Q_R with the weights.
    u = np.matmul(endpoint_weights(q), QR.reshape(m, n, q, size))  # (m, n, n q)
    Z = u @ alpha.reshape(m, size, 2 * n)
    D = Mp1 - C1
    rhs = V + D @ Y1 - h * Z
    try:
        M1inv = np.linalg.inv(M1)
    except np.linalg.LinAlgError:
        M1inv = np.full_like(M1, np.inf)
    # 1-norm condition number: as good a singularity test as the SVD, far cheaper.
    cond = np.abs(M1).sum(axis=1).max(axis=-1) * np.abs(M1inv).sum(axis=1).max(axis=-1)
    if not np.all(np.isfinite(cond)) or np.any(cond > SINGULAR_CONDITION):
        raise FloquetInputError(
            "the mass matrix is singular at the end of an interval (condition number "
            f"{np.max(cond):.3g}); y' cannot be recovered"
        )
    Yd = M1inv @ rhs
    return np.concatenate([Y1, Yd], axis=1), alpha


def _is_unit_mass(Mc: Array) -> bool:
    """Whether Chebyshev coefficients (m, n, n, L) are those of the constant identity."""
    n = Mc.shape[1]
    return bool(np.all(Mc[..., 1:] == 0.0) and np.all(Mc[..., 0] == np.eye(n)[None]))


def _fourier_values(cos: Array, sin: Array, omega: float, t: Array) -> Array:
    """Fourier series values, shape (s, n, p), at times t (s,)."""
    phase = np.multiply.outer(t, np.arange(cos.shape[0]) * omega)
    return np.tensordot(np.cos(phase), cos, axes=1) + np.tensordot(np.sin(phase), sin, axes=1)


def _fourier_derivative(cos: Array, sin: Array, omega: float) -> tuple[Array, Array]:
    k = (np.arange(cos.shape[0]) * omega)[:, None, None]
    return k * sin, -k * cos


def _pad(a: Array, H: int) -> Array:
    if a.shape[0] == H + 1:
        return a
    out = np.zeros((H + 1, *a.shape[1:]))
    out[: a.shape[0]] = a
    return out


def fourier_state_transition(
    cos: Array, sin: Array, omega: float, t_end: float, q: int, m: int = 1
) -> tuple[Array, Array, Array]:
    """Φ(t_end) of x' = A(t) x for a Fourier state matrix (state-space formulation).

    Parameters
    ----------
    cos, sin : ndarray, shape (H + 1, N, N)
        Fourier coefficients of A(t), fundamental frequency ``omega`` (rad/time).
    omega : float
        2π / period.
    t_end : float
        End time (the expansion covers [0, t_end]).
    q : int
        Terms per subinterval.
    m : int
        Number of equal subintervals.

    Returns
    -------
    phi : ndarray, shape (N, N)
        Φ(t_end) = Φ_m ⋯ Φ_1.
    phis : ndarray, shape (m, N, N)
        The subinterval factors.
    beta : ndarray, shape (m, N, q, N)
        Solution coefficients (for error estimation).
    """
    h = t_end / m
    starts = np.arange(m) * h
    Ac = fourier_coefficients(cos, sin, omega, starts, h, 2 * q - 1)
    phis, beta = state_space_solve(Ac, h, q)
    return _chain(phis), phis, beta


def _direct_fourier_parts(
    mass: tuple[Array, Array],
    damping: tuple[Array, Array],
    stiffness: tuple[Array, Array],
    omega: float,
    t_end: float,
    q: int,
    m: int,
):
    H = max(mass[0].shape[0], damping[0].shape[0], stiffness[0].shape[0]) - 1
    mc, ms = (_pad(a, H) for a in mass)
    cc, cs = (_pad(a, H) for a in damping)
    kc, ks = (_pad(a, H) for a in stiffness)
    m1c, m1s = _fourier_derivative(mc, ms, omega)
    m2c, m2s = _fourier_derivative(m1c, m1s, omega)
    c1c, c1s = _fourier_derivative(cc, cs, omega)
    pc, ps = cc - 2.0 * m1c, cs - 2.0 * m1s
    rc, rs = m2c - c1c + kc, m2s - c1s + ks
    h = t_end / m
    starts = np.arange(m) * h
    L = 2 * q - 1
    # One pass over the harmonics for all three series.
    stacked_c = np.concatenate([mc, pc, rc], axis=1)
    stacked_s = np.concatenate([ms, ps, rs], axis=1)
    coef = fourier_coefficients(stacked_c, stacked_s, omega, starts, h, L)
    n = mc.shape[1]
    Mc, Pc, Rc = coef[:, :n], coef[:, n : 2 * n], coef[:, 2 * n :]
    grid = np.arange(m + 1) * h
    vals = _fourier_values(
        np.concatenate([mc, m1c, cc], axis=1), np.concatenate([ms, m1s, cs], axis=1), omega, grid
    )
    Mv, Mpv, Cv = vals[:, :n], vals[:, n : 2 * n], vals[:, 2 * n :]
    start = (Mv[:-1], Mpv[:-1], Cv[:-1])
    end = (Mv[1:], Mpv[1:], Cv[1:])
    return Mc, Pc, Rc, start, end, h


def fourier_direct_transition(
    mass: tuple[Array, Array],
    damping: tuple[Array, Array],
    stiffness: tuple[Array, Array],
    omega: float,
    t_end: float,
    q: int,
    m: int = 1,
) -> tuple[Array, Array, Array]:
    """Φ(t_end) of M y'' + C y' + K y = 0 with Fourier coefficients (direct formulation).

    Parameters
    ----------
    mass, damping, stiffness : tuple (cos, sin) of ndarray, shape (H + 1, n, n)
        Fourier coefficients (harmonic counts may differ), frequency ``omega``.
    omega : float
        2π / period (rad/time).
    t_end : float
        End time.
    q : int
        Terms per subinterval.
    m : int
        Number of equal subintervals.

    Returns
    -------
    phi : ndarray, shape (2n, 2n)
        Φ(t_end), state order (y, y').
    phis : ndarray, shape (m, 2n, 2n)
    alpha : ndarray, shape (m, n, q, 2n)
    """
    Mc, Pc, Rc, start, end, h = _direct_fourier_parts(mass, damping, stiffness, omega, t_end, q, m)
    phis, alpha = direct_solve(Mc, Pc, Rc, start, end, h, q)
    return _chain(phis), phis, alpha


def _chain(phis: Array) -> Array:
    phi = phis[0]
    for p in phis[1:]:
        phi = p @ phi
    return phi


# ------------------------------------------------------------- error estimation
def _coefficient_tail(coef: Array) -> tuple[Array, Array, Array]:
    """Per-subinterval tail estimate ‖δΦ_j‖_F, the rounding floor, and the envelope.

    ``coef`` has shape (m, units, q, columns).
    """
    q = coef.shape[2]
    a = np.abs(coef)
    last = a[:, :, max(q - 2, 0) :, :].sum(axis=2)  # (m, units, cols)
    tail = np.sqrt((last**2).sum(axis=(1, 2)))
    scale = a.max(axis=(1, 2, 3))
    floor = 32.0 * _EPS * q * scale
    envelope = a.max(axis=(0, 1, 3))
    return tail, floor, envelope


def exponent_error(phi: Array, dphi: float, t_end: float) -> float:
    """Estimated absolute error in the real parts of the exponents from ‖δΦ‖.

    Parameters
    ----------
    phi : ndarray, shape (N, N)
        Φ(t_end).
    dphi : float
        Estimate of ‖δΦ‖₂.
    t_end : float
        Time over which Φ was computed.

    Returns
    -------
    float
        max over the resolved multipliers (|λ_i| ≥ √eps · max |λ|) of
        min(κ_i δ, 2√(‖Φ‖ δ)) / (|λ_i| t_end), κ_i the eigenvalue condition number.
    """
    return exponent_error_and_eigenvalues(phi, dphi, t_end)[0]


def exponent_error_and_eigenvalues(
    phi: Array, dphi: float, t_end: float
) -> tuple[float, NDArray[np.complex128]]:
    """:func:`exponent_error` and the eigenvalues of Φ, from one eigen-decomposition."""
    lam, V = np.linalg.eig(phi)
    if dphi == 0.0:
        return 0.0, lam
    if not math.isfinite(dphi):
        return math.inf, lam
    try:
        Vinv = np.linalg.inv(V)
    except np.linalg.LinAlgError:
        return math.inf, lam  # defective: no first-order eigenvalue bound
    # κ_i = ‖v_i‖‖w_i‖ with the left vectors w_i the rows of V⁻¹ (so that w_iᴴv_i = 1).
    kappa = np.linalg.norm(V, axis=0) * np.linalg.norm(Vinv, axis=1)
    mod = np.abs(lam)
    top = mod.max()
    if not top > 0:
        return math.inf, lam
    sel = mod >= _RESOLVED * top
    norm = np.linalg.norm(phi)  # Frobenius: an upper bound of the 2-norm, and cheap
    dl = np.minimum(kappa[sel] * dphi, 2.0 * np.sqrt(norm * dphi))
    return float(np.max(dl / (mod[sel] * t_end))), lam


# ------------------------------------------------------------ discretisations
class _Discretization:
    """A system prepared for one formulation: solve(q, m) -> (phis, coefficients)."""

    units: int
    bandwidth: float

    def solve(self, q: int, m: int) -> tuple[Array, Array]:
        raise NotImplementedError


def _spectral_radius(A: Array) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(A)))) if A.size else 0.0


def _bandwidth_of_interpolant(L: int, t_end: float) -> float:
    """Frequency (rad/time) whose exponential needs about L terms on [0, t_end]."""
    z = 0.0
    while z < 1e4 and bessel_terms(z, 1e-16) < L:
        z = 1.25 * z + 0.5
    return 2.0 * z / t_end


class _FourierStateSpace(_Discretization):
    def __init__(self, series_cos: Array, series_sin: Array, omega: float, t_end: float) -> None:
        self.cos, self.sin, self.omega, self.t_end = series_cos, series_sin, omega, t_end
        self.units = series_cos.shape[1]

    @functools.cached_property
    def bandwidth(self) -> float:  # only needed when q is chosen automatically
        return _spectral_radius(self.cos[0]) + _top_harmonic(self.cos, self.sin) * self.omega

    def solve(self, q: int, m: int) -> tuple[Array, Array]:
        h = self.t_end / m
        Ac = fourier_coefficients(self.cos, self.sin, self.omega, np.arange(m) * h, h, 2 * q - 1)
        return state_space_solve(Ac, h, q)


class _CallableStateSpace(_Discretization):
    def __init__(self, func: Callable[[Array], Array], t_end: float) -> None:
        self.func, self.t_end = func, t_end
        coef = chebyshev_interpolate(func, np.zeros(1), t_end)
        self.units = coef.shape[1]
        self.bandwidth = _spectral_radius(_mean_of(coef[0])) + _bandwidth_of_interpolant(
            coef.shape[-1], t_end
        )

    def solve(self, q: int, m: int) -> tuple[Array, Array]:
        h = self.t_end / m
        Ac = chebyshev_interpolate(self.func, np.arange(m) * h, h, min_terms=2 * q - 1)
        return state_space_solve(Ac, h, q)


class _FourierDirect(_Discretization):
    def __init__(self, system: PeriodicSystem, t_end: float) -> None:
        self.parts = []
        for role in ("mass", "damping", "stiffness"):
            c = system.coefficient(role)
            if c.series is not None:
                self.parts.append((c.series.cos, c.series.sin))
            else:
                const = np.asarray(c.const, dtype=float)[None]
                self.parts.append((const, np.zeros_like(const)))
        self.omega = 2.0 * math.pi / system.period
        self.t_end = t_end
        self.units = system.n

    @functools.cached_property
    def bandwidth(self) -> float:  # only needed when q is chosen automatically
        top = max(_top_harmonic(*p) for p in self.parts)
        mean = [part[0][0] for part in self.parts]
        return _second_order_radius(*mean) + top * self.omega

    def solve(self, q: int, m: int) -> tuple[Array, Array]:
        _, phis, alpha = fourier_direct_transition(*self.parts, self.omega, self.t_end, q, m)
        return phis, alpha


class _CallableDirect(_Discretization):
    def __init__(self, system: PeriodicSystem, t_end: float) -> None:
        self.system, self.t_end = system, t_end
        self.units = system.n
        n = system.n
        self.roles = [system.coefficient(r) for r in ("mass", "damping", "stiffness")]
        coef = chebyshev_interpolate(self._stacked, np.zeros(1), t_end)
        mean = _mean_of(coef[0])
        self.bandwidth = _second_order_radius(
            mean[:, :n], mean[:, n : 2 * n], mean[:, 2 * n :]
        ) + _bandwidth_of_interpolant(coef.shape[-1], t_end)

    def _stacked(self, t: Array) -> Array:
        return np.concatenate([np.asarray(c(t), dtype=float) for c in self.roles], axis=-1)

    def solve(self, q: int, m: int) -> tuple[Array, Array]:
        from numpy.polynomial import chebyshev as npcheb

        n = self.units
        h = self.t_end / m
        coef = chebyshev_interpolate(self._stacked, np.arange(m) * h, h, min_terms=2 * q + 3)
        Mc, Cc, Kc = coef[:, :, :n], coef[:, :, n : 2 * n], coef[:, :, 2 * n :]
        # d/dt = (2/h) d/dx on the subinterval.
        Mp = npcheb.chebder(Mc, 1, scl=2.0 / h, axis=-1)
        Mpp = npcheb.chebder(Mp, 1, scl=2.0 / h, axis=-1)
        Cp = npcheb.chebder(Cc, 1, scl=2.0 / h, axis=-1)
        L = Mc.shape[-1]
        Pc = Cc - 2.0 * _padlast(Mp, L)
        Rc = _padlast(Mpp, L) - _padlast(Cp, L) + Kc
        alt = np.where(np.arange(L) % 2 == 0, 1.0, -1.0)

        def at0(c: Array) -> Array:
            return _padlast(c, L) @ alt

        def at1(c: Array) -> Array:
            return c.sum(axis=-1)

        start = (at0(Mc), at0(Mp), at0(Cc))
        end = (at1(Mc), at1(Mp), at1(Cc))
        return direct_solve(Mc, Pc, Rc, start, end, h, q)


def _padlast(c: Array, L: int) -> Array:
    extra = L - c.shape[-1]
    if extra <= 0:
        return c
    return np.concatenate([c, np.zeros((*c.shape[:-1], extra))], axis=-1)


def _mean_of(coef: Array) -> Array:
    """Mean over [0, 1] of a function from its coefficients, shape (..., L) -> (...)."""
    return coef @ endpoint_weights(coef.shape[-1])


def _top_harmonic(cos: Array, sin: Array) -> int:
    mag = np.maximum(np.abs(cos).max(axis=(1, 2)), np.abs(sin).max(axis=(1, 2)))
    nz = np.flatnonzero(mag > 1e-14 * max(mag.max(), 1e-300))
    return int(nz[-1]) if nz.size else 0


def _second_order_radius(M: Array, C: Array, K: Array) -> float:
    """Spectral radius of the companion matrix of the mean coefficients (or a bound)."""
    n = M.shape[0]
    try:
        if np.linalg.cond(M) > 1e12:
            raise np.linalg.LinAlgError
        a = np.zeros((2 * n, 2 * n))
        a[:n, n:] = np.eye(n)
        a[n:] = -np.linalg.solve(M, np.concatenate([K, C], axis=1))
        return _spectral_radius(a)
    except np.linalg.LinAlgError:
        mn = max(np.linalg.norm(M, 2), 1e-300)
        return math.sqrt(np.linalg.norm(K, 2) / mn) + np.linalg.norm(C, 2) / mn


# --------------------------------------------------------------- the control loop
def _terms_for(bandwidth: float, h: float, target: float) -> int:
    # The Bessel bound is pessimistic for the solution (measured: by ~6 terms on the
    # trig-polynomial and Mathieu cases); the control loop adds terms when needed.
    return max(bessel_terms(bandwidth * h / 2.0, target) - 4, _MIN_TERMS)


def _comparison_terms(q: int) -> int:
    """Terms q − Δ of the comparison solution (Δ even: even and odd terms decay apart)."""
    return max(q - 2 * max(1, round(q / 12)), 2)


def _choose_subintervals(units: int, bandwidth: float, t_end: float, target: float) -> int:
    best, best_cost = 1, math.inf
    for m in (1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64):
        q = _terms_for(bandwidth, t_end / m, target / m)
        if q > _MAX_TERMS:
            continue
        cost = 0.0
        for terms in (q, _comparison_terms(q)):
            size = units * terms
            # LU + assembly + a fixed per-subinterval overhead, in units of the LU
            # flop count; the weights are a least-squares fit of measured run times.
            cost += m * (size**3 / 3.0 + 580.0 * size * size + 1.3e6)
        if cost < best_cost:
            best, best_cost = m, cost
    return best


def exponent_difference(phi: Array, other: Array, t_end: float) -> float:
    """Largest difference of the real exponents of two transition matrices.

    Both spectra are sorted by real exponent, which is the optimal matching for the
    ∞-norm of real numbers. Only resolved multipliers (|λ| ≥ √eps max|λ| in ``phi``)
    count: their exponents are the ones whose absolute accuracy is meaningful.
    """
    a = np.abs(np.linalg.eigvals(phi))
    b = np.abs(np.linalg.eigvals(other))
    top = a.max()
    if not top > 0 or not np.all(np.isfinite(b)):
        return math.inf
    a.sort()
    b.sort()
    keep = a >= _RESOLVED * top
    with np.errstate(divide="ignore"):
        diff = np.abs(np.log(a[keep]) - np.log(np.maximum(b[keep], 1e-300))) / t_end
    return float(diff.max()) if diff.size else 0.0


def _control(
    disc: _Discretization,
    t_end: float,
    tol: float,
    terms: int | None,
    subintervals: int | None,
) -> Transition:
    target = SAFETY * tol
    if terms is not None:
        # The caller fixed the resolution: one solve, and the tail estimate reported.
        m = subintervals or 1
        phis, coef = disc.solve(terms, m)
        phi = _chain(phis)
        if not np.all(np.isfinite(phi)):
            raise ConvergenceError("the Chebyshev system could not be solved (non-finite Φ)")
        err, lam = _tail_error(phi, coef, t_end)
        return Transition(
            phi=phi,
            work={"terms": int(terms), "subintervals": int(m)},
            error_estimate=err,
            eigenvalues=lam,
        )
    # Error in Φ that maps to `target` for a well-conditioned multiplier of modulus 1.
    phi_target = target * t_end
    if subintervals is not None:
        m = subintervals
    elif terms is not None:
        m = 1
    else:
        m = _choose_subintervals(disc.units, disc.bandwidth, t_end, phi_target)
    if terms is not None:
        q = terms
    else:
        q = _terms_for(disc.bandwidth, t_end / m, phi_target / m)
        if disc.units * q < 120:
            # Small systems: a generous first guess is cheaper than a second solve.
            q += 6
    previous = math.inf
    last: tuple[int, int, Array] | None = None
    for _ in range(_MAX_ITER):
        phis, coef = disc.solve(q, m)
        phi = _chain(phis)
        if last is None and terms is None:
            accepted = _accept_by_tail(phi, coef, t_end, target, q, m)
            if accepted is not None:
                return accepted
        if last is not None and last[1] == m and last[0] < q:
            # The previous, coarser solution is the comparison: no extra solve.
            qc, phi_c = last[0], last[2]
        else:
            qc = _comparison_terms(q)
            phi_c = _chain(disc.solve(qc, m)[0])
        if not (np.all(np.isfinite(phi)) and np.all(np.isfinite(phi_c))):
            raise ConvergenceError("the Chebyshev system could not be solved (non-finite Φ)")
        last = (q, m, phi)
        # The relative change of Φ, in exponent units, also counts: the real parts
        # alone miss errors that move multipliers along the circle |λ| = const (as at a
        # Mathieu transition curve, where a double multiplier splits either way).
        rel = float(np.linalg.norm(phi - phi_c) / (np.linalg.norm(phi) * t_end))
        diff = max(exponent_difference(phi, phi_c, t_end), rel)
        tail, floor, envelope = _coefficient_tail(coef)
        slope = _decay_slope(envelope)
        # The difference is the error of the q − Δ solution; the q solution is better
        # by about the observed coefficient decay over Δ terms (credited at most 10×).
        err = diff * min(1.0, max(math.exp(min(q - qc, 4) * slope), 0.1))
        work = {"terms": int(q), "subintervals": int(m)}
        at_floor = bool(np.all(tail <= floor)) or diff >= 0.5 * previous
        if err <= target or at_floor or (terms is not None and subintervals is not None):
            return Transition(phi=phi, work=work, error_estimate=err)
        previous = diff
        ratio = err / target
        if slope < -0.05:
            q_new = q + math.ceil(math.log(ratio) / -slope) + 1
            q_new = min(max(q_new, q + 2), 2 * q)
        else:
            q_new = math.ceil(1.5 * q) + 2
        if terms is not None:
            # q fixed by the caller: refine by splitting the interval instead.
            m *= 2
        elif q_new > _MAX_TERMS and subintervals is None:
            factor = math.ceil(q_new / (0.6 * _MAX_TERMS))
            m *= factor
            q = max(math.ceil(q_new / factor) + 6, _MIN_TERMS)
        else:
            q = min(q_new, 4 * _MAX_TERMS)
    raise ConvergenceError(
        f"Chebyshev expansion did not reach tol={tol:g} (estimate {err:.3g} with "
        f"{q} terms on {m} subintervals)"
    )


#: The tail test accepts a first solution only when its coefficients fall at least this
#: fast (log per term) over their last half: well inside the super-geometric regime of
#: an entire solution, where the first neglected coefficient is far below the last kept.
_TAIL_SLOPE = -0.5
#: Safety factor on the tail: the estimate is ten times the last two coefficients.
_TAIL_SAFETY = 1.0


def _accept_by_tail(
    phi: Array, coef: Array, t_end: float, target: float, q: int, m: int
) -> Transition | None:
    """Accept a first solution without a comparison solve when its tail is tiny.

    When the solution's Chebyshev coefficients decay fast, the truncation error of
    Φ is bounded by the size of the last coefficients; ten times their sum, chained
    over the subintervals, is mapped to the exponents by :func:`exponent_error`. If
    that is below the target, the second (comparison) solve is skipped.
    Returns None when the test is inconclusive.
    """
    if not np.all(np.isfinite(phi)):
        return None
    if _decay_slope(_coefficient_tail(coef)[2]) > _TAIL_SLOPE:
        return None
    err, lam = _tail_error(phi, coef, t_end)
    if err > target:
        return None
    return Transition(
        phi=phi, work={"terms": int(q), "subintervals": int(m)}, error_estimate=err, eigenvalues=lam
    )


def _tail_error(phi: Array, coef: Array, t_end: float) -> tuple[float, NDArray[np.complex128]]:
    """Exponent error estimated from the last two coefficients, and Φ's eigenvalues."""
    tail, floor, _ = _coefficient_tail(coef)
    norm = float(np.linalg.norm(phi))  # Frobenius: a cheap upper bound of the 2-norm
    dphi = _TAIL_SAFETY * float(np.sum(np.maximum(tail, floor))) * max(1.0, norm)
    return exponent_error_and_eigenvalues(phi, dphi, t_end)


def _decay_slope(envelope: Array) -> float:
    """Average slope of log|coefficient| over the last half of the expansion."""
    q = envelope.size
    if q < 8:
        return 0.0
    pair = np.maximum(envelope[:-1], envelope[1:])
    pair = np.maximum(pair, 1e-300)
    a = q // 2
    b = q - 2
    return float((math.log(pair[b]) - math.log(pair[a])) / (b - a))


# ----------------------------------------------------------------- the methods
_OPTIONS: dict[str, Any] = {"terms": None, "subintervals": None, "expm_constant": True}


class _ChebBase(FloquetMethod):
    """Shared option checking and the constant-coefficient short cut."""

    options: ClassVar[dict[str, Any]] = dict(_OPTIONS)

    def __init__(self, **options: Any) -> None:
        super().__init__(**options)
        for key in ("terms", "subintervals"):
            value = self.config[key]
            if value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise FloquetInputError(f"{key} must be a positive integer or None, got {value!r}")
            self.config[key] = int(value)
        if self.config["terms"] is not None and self.config["terms"] < 2:
            raise FloquetInputError(f"terms must be at least 2, got {self.config['terms']}")

    def _constant(self, system: PeriodicSystem, t_end: float) -> Transition | None:
        if not (self.config["expm_constant"] and system.is_constant):
            return None
        A = system.state_matrix(0.0)
        from scipy.linalg import expm  # only here: saves every sweep worker ~0.1 s

        phi = expm(t_end * A)
        dphi = 4.0 * _EPS * np.linalg.norm(phi, 2) * max(1.0, t_end * np.linalg.norm(A, 2))
        err = exponent_error(phi, dphi, t_end)
        return Transition(phi=phi, work={"terms": 0, "subintervals": 1}, error_estimate=err)

    def _run(self, disc: _Discretization, t_end: float, tol: float) -> Transition:
        return _control(disc, t_end, tol, self.config["terms"], self.config["subintervals"])


def _state_space_discretization(system: PeriodicSystem, t_end: float) -> _Discretization:
    series = system.state_fourier()  # raises for a singular constant mass matrix
    omega = 2.0 * math.pi / system.period
    if series is not None:
        return _FourierStateSpace(series.cos, series.sin, omega, t_end)
    # Periodic mass or callables: A(t) = [[0, I], [-M⁻¹K, -M⁻¹C]] is interpolated; this
    # raises FloquetInputError when M(t) is singular at a sample.
    return _CallableStateSpace(system.state_matrix, t_end)


class ChebStateSpace(_ChebBase):
    r"""Chebyshev state-space formulation (Wu & Sinha 1994, section 2.2, eqs. 9-13).

    x(τ) = x0 + t_end ∫₀^τ A x with A(t) expanded in shifted Chebyshev series (exactly,
    via Bessel functions, for Fourier systems; by converged interpolation otherwise).
    Needs M(t) invertible; a singular mass matrix raises
    :class:`~rotorstab.errors.FloquetInputError`.

    Options
    -------
    terms : int, optional
        q, the number of terms per subinterval (default: chosen to meet tol).
    subintervals : int, optional
        Number of equal subintervals (default: chosen by a cost model).
    expm_constant : bool
        For constant systems return expm(t_end A) (work terms = 0). Default True.
    """

    name = "cheb-ss"

    def transition(self, system: PeriodicSystem, t_end: float, tol: float) -> Transition:
        """Φ(t_end) to the accuracy tol (see the module docstring)."""
        const = self._constant(system, t_end)
        if const is not None:
            return const
        return self._run(_state_space_discretization(system, t_end), t_end, tol)


class ChebDirect(_ChebBase):
    r"""Chebyshev direct second-order formulation (Wu & Sinha 1994, section 2.1, eqs. 1-5).

    Expands y (n functions, not 2n) for M y'' + C y' + K y = 0 integrated twice; M(t)
    may be periodic and is never inverted inside the expansion — only M(t_end), to
    recover y'(t_end) from eq. 2. A first-order system raises
    :class:`~rotorstab.errors.FloquetInputError` (use ``cheb-ss`` or ``cheb``).

    Options
    -------
    terms, subintervals, expm_constant
        As for :class:`ChebStateSpace`.
    """

    name = "cheb-direct"

    def transition(self, system: PeriodicSystem, t_end: float, tol: float) -> Transition:
        """Φ(t_end) to the accuracy tol (see the module docstring)."""
        if system.order != 2:
            raise FloquetInputError(
                "cheb-direct needs a second-order system (M y'' + C y' + K y = 0); "
                "use 'cheb-ss' or 'cheb' for a first-order one"
            )
        const = self._constant(system, t_end)
        if const is not None:
            return const
        disc = (
            _FourierDirect(system, t_end) if system.is_fourier else _CallableDirect(system, t_end)
        )
        return self._run(disc, t_end, tol)


class ChebAuto(_ChebBase):
    """The default Chebyshev method: direct for second-order systems, state space otherwise.

    Options
    -------
    terms, subintervals, expm_constant
        As for :class:`ChebStateSpace`.
    """

    name = "cheb"

    def transition(self, system: PeriodicSystem, t_end: float, tol: float) -> Transition:
        """Φ(t_end) by :class:`ChebDirect` or :class:`ChebStateSpace`."""
        impl = ChebDirect if system.order == 2 else ChebStateSpace
        solver = impl.__new__(impl)
        solver.config = self.config
        return solver.transition(system, t_end, tol)
