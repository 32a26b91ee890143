r"""Shifted Chebyshev polynomials: operational matrices and expansions (Wu & Sinha 1994).

Everything here works on coefficient vectors in the basis of the shifted Chebyshev
polynomials of the first kind on [0, 1],

.. math:: f(\tau) = \sum_{k=0}^{L-1} c_k T^*_k(\tau), \qquad T^*_k(\tau) = T_k(2\tau - 1),

with the first coefficient *not* halved. A time interval [t0, t0 + h] is mapped to
τ = (t − t0)/h. Arrays of coefficients carry the Chebyshev index on their last axis
(for functions) or on axis −2 (for the columns of an operator's right-hand side).

The matrices depend only on the number of terms q and are cached:

* :func:`integration_matrix` — G, the integration operational matrix of Wu & Sinha's (1994)
  Appendix: the coefficients of :math:`\int_0^\tau f` are ``G @ c`` (truncated to q).
  G is tridiagonal plus a dense first row (:func:`integration_stencil`).
* :func:`product_matrices` — Q(d), the product operational matrix of the Appendix:
  the coefficients of f·y are ``Q(d) @ a`` for f with coefficients d (known up to
  degree 2q − 2) and y with coefficients a (q terms).
* :func:`trig_coefficients` — exact expansions of cos θx and sin θx (Jacobi-Anger,
  Bessel functions), cached by (L, θ).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from rotorstab.errors import ConvergenceError

__all__ = [
    "bessel_terms",
    "chebyshev_interpolate",
    "endpoint_weights",
    "fourier_coefficients",
    "integrate",
    "integration_matrix",
    "integration_stencil",
    "product_indices",
    "product_matrices",
    "product_operator",
    "trig_coefficients",
]

Array = NDArray[np.float64]


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@lru_cache(maxsize=256)
def integration_stencil(q: int) -> tuple[Array, Array, Array]:
    r"""The non-zero entries of the integration operational matrix G, shape (q, q).

    From :math:`\int T_k = T_{k+1}/(2(k+1)) - T_{k-1}/(2(k-1))` on [−1, 1] and
    dτ = dx/2: G has a sub-diagonal, a super-diagonal and a dense first row (the
    constant that makes the integral vanish at τ = 0).

    Returns
    -------
    row0 : ndarray, shape (q,)
        G[0, :].
    sub : ndarray, shape (q,)
        ``sub[k] = G[k, k-1]`` for k ≥ 1 (``sub[0]`` unused, 0).
    sup : ndarray, shape (q,)
        ``sup[k] = G[k, k+1]`` for 1 ≤ k ≤ q − 2 (others 0).
    """
    k = np.arange(q, dtype=float)
    sub = np.zeros(q)
    sup = np.zeros(q)
    if q > 1:
        sub[1:] = 1.0 / (4.0 * k[1:])
        sub[1] = 0.5
    if q > 2:
        sup[1 : q - 1] = -1.0 / (4.0 * k[1 : q - 1])
    # Row 0: minus the value at τ = 0 (x = −1) of the non-constant part, plus the
    # T_0 contributions of ∫T_0 and ∫T_1.
    row0 = np.zeros(q)
    row0[0] = 0.5
    if q > 1:
        row0[1] = -0.125
    if q > 2:
        j = k[2:]
        sign = np.where(np.arange(2, q) % 2 == 0, 1.0, -1.0)
        # value at x = -1 of T_{j+1}/(2(j+1)) - T_{j-1}/(2(j-1)) is
        # (-1)^{j+1} [1/(2(j+1)) - 1/(2(j-1))]; subtract it, then halve for dτ.
        row0[2:] = -0.5 * (-sign) * (1.0 / (2.0 * (j + 1.0)) - 1.0 / (2.0 * (j - 1.0)))
    return _readonly(row0), _readonly(sub), _readonly(sup)


@lru_cache(maxsize=256)
def integration_matrix(q: int) -> Array:
    r"""The integration operational matrix G, shape (q, q) (Wu & Sinha 1994, Appendix, transposed).

    ``G @ c`` are the first q coefficients of :math:`\int_0^\tau f(s)\,ds` for
    f with coefficients c (the T*_q term of the integral of T*_{q-1} is dropped).
    """
    row0, sub, sup = integration_stencil(q)
    G = np.zeros((q, q))
    G[0] = row0
    idx = np.arange(1, q)
    G[idx, idx - 1] = sub[1:]
    if q > 2:
        G[idx[:-1], idx[:-1] + 1] = sup[1 : q - 1]
    return _readonly(G)


def integrate(X: Array) -> Array:
    """Apply G along axis −2 of X.

    Parameters
    ----------
    X : ndarray, shape (..., q, p)
        Columns of Chebyshev coefficients (index on axis −2).

    Returns
    -------
    ndarray, shape (..., q, p)
        ``G @ X``. A batched dense product: G is sparse, but for the sizes here BLAS
        beats the strided sparse update (measured).
    """
    return np.matmul(integration_matrix(X.shape[-2]), X)


@lru_cache(maxsize=256)
def endpoint_weights(q: int) -> Array:
    r"""Weights w with :math:`\int_0^1 f\,d\tau = w \cdot c`, shape (q,).

    :math:`\int_0^1 T^*_k = 1/(1 - k^2)` for even k and 0 for odd k.
    """
    k = np.arange(q)
    w = np.zeros(q)
    even = k[k % 2 == 0].astype(float)
    w[k % 2 == 0] = 1.0 / (1.0 - even * even)
    return _readonly(w)


@lru_cache(maxsize=256)
def product_indices(q: int) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Index arrays |i − j| and i + j, shape (q, q), for assembling Q(d)."""
    i, j = np.indices((q, q))
    return _readonly(np.abs(i - j)), _readonly(i + j)


def _product_parts(d: Array, q: int) -> tuple[Array, Array, Array]:
    """Strided views of the Toeplitz and Hankel parts of Q(d), and d padded."""
    L = d.shape[-1]
    need = 2 * q - 1
    if L < need:
        d = np.concatenate([d, np.zeros((*d.shape[:-1], need - L))], axis=-1)
    # Toeplitz part d_|i-j| from the symmetric extension [d_{q-1} … d_1 d_0 d_1 … d_{q-1}]
    # and Hankel part d_{i+j}, both as strided views (no gather); doubling d_0 in the
    # Toeplitz part gives the diagonal d_0 + d_2i/2. Row 0 is set separately.
    sym = np.concatenate([d[..., q - 1 : 0 : -1], 2.0 * d[..., :1], d[..., 1:q]], axis=-1)
    windows = np.lib.stride_tricks.sliding_window_view
    toeplitz = windows(sym, q, axis=-1)[..., ::-1, :]
    hankel = windows(d[..., :need], q, axis=-1)
    return toeplitz, hankel, d


def product_matrices(d: Array, q: int) -> Array:
    r"""Product operational matrices Q(d) for many coefficient vectors at once.

    From :math:`T_k T_j = (T_{k+j} + T_{|k-j|})/2`: for f = Σ d_k T*_k and
    y = Σ a_j T*_j the first q coefficients of f·y are ``Q(d) @ a`` with
    ``Q_00 = d_0``, ``Q_0j = d_j/2`` (j ≥ 1), ``Q_i0 = d_i`` and
    ``Q_ij = (d_|i−j| + d_{i+j})/2 + d_0 δ_ij/2`` (i, j ≥ 1) — Wu & Sinha (1994), Appendix.

    Parameters
    ----------
    d : ndarray, shape (..., L)
        Coefficients of the multiplier functions; entries beyond L are taken as zero
        (L ≥ 2q − 1 makes the truncated product exact; more are ignored).
    q : int
        Number of terms of y.

    Returns
    -------
    ndarray, shape (..., q, q)
    """
    toeplitz, hankel, d = _product_parts(d, q)
    Q = toeplitz + hankel
    Q *= 0.5
    Q[..., 0, :] = 0.5 * d[..., :q]
    Q[..., 0, 0] = d[..., 0]
    return Q


def product_operator(d: Array, q: int) -> Array:
    r"""The assembled product operator of a matrix function, in block layout.

    For F(t) with entries f_ij = Σ_k d_ijk T*_k and a vector function y with
    coefficients a (ordered state-major: index j·q + k), the coefficients of F y are
    ``P @ a``. This is Wu & Sinha's (1994) "assembly of the product operational matrices"
    (A_p, C_p, K_p ...), built directly in its final layout.

    Parameters
    ----------
    d : ndarray, shape (..., n, p, L)
        Chebyshev coefficients of the entries of F.
    q : int
        Number of terms.

    Returns
    -------
    ndarray, shape (..., n*q, p*q)
        Block (i, j) is Q(d_ij).
    """
    *lead, n, p, _ = d.shape
    toeplitz, hankel, d = _product_parts(d, q)
    out = np.empty((*lead, n, q, p, q))
    # (..., n, p, a, c) -> (..., n, a, p, c)
    perm = (*range(len(lead)), len(lead), len(lead) + 2, len(lead) + 1, len(lead) + 3)
    np.add(toeplitz.transpose(perm), hankel.transpose(perm), out=out)
    out *= 0.5
    out[..., 0, :, :] = 0.5 * d[..., :q]
    out[..., 0, :, 0] = d[..., 0]
    return out.reshape(*lead, n * q, p * q)


def bessel_j(L: int, x: float) -> Array:
    """Bessel functions J_0(x) … J_{L−1}(x) of the first kind, integer orders.

    Miller's backward recurrence J_{k−1} = (2k/x) J_k − J_{k+1}, started well above
    both L and x and normalized by J_0 + 2 Σ J_{2k} = 1: stable for every order, and
    accurate to a few ulps of the largest J_k (tested against scipy.special.jv). Plain
    numpy, so that a sweep worker need not import scipy.special.

    Parameters
    ----------
    L : int
        Number of orders.
    x : float
        Argument (any sign: J_k(−x) = (−1)^k J_k(x)).

    Returns
    -------
    ndarray, shape (L,)
    """
    out = np.zeros(L)
    if L == 0:
        return out
    ax = abs(float(x))
    if ax == 0.0:
        out[0] = 1.0
        return out
    top = L + int(ax) + 30 + int(math.sqrt(40.0 * (L + ax)))
    top += top % 2  # even, so that the normalization sum ends on an even order
    values = np.zeros(top + 1)
    j_next, j = 0.0, 1e-300
    for k in range(top, 0, -1):
        values[k] = j
        j_next, j = j, (2.0 * k / ax) * j - j_next
        if abs(j) > 1e250:  # rescale: only ratios matter until the normalization
            values[k:] *= 1e-250
            j_next *= 1e-250
            j *= 1e-250
    values[0] = j
    norm = values[0] + 2.0 * values[2::2].sum()
    out[:] = values[:L] / norm
    if x < 0:
        out[1::2] *= -1.0
    return out


@lru_cache(maxsize=4096)
def trig_coefficients(L: int, theta: float) -> tuple[Array, Array]:
    r"""Exact Chebyshev coefficients of cos(θx) and sin(θx) on x ∈ [−1, 1].

    Jacobi-Anger: :math:`\cos\theta x = J_0(\theta) + 2\sum_{m\ge1}(-1)^m J_{2m}(\theta)
    T_{2m}(x)`, :math:`\sin\theta x = 2\sum_{m\ge0}(-1)^m J_{2m+1}(\theta)T_{2m+1}(x)`.

    Parameters
    ----------
    L : int
        Number of coefficients.
    theta : float
        Half the phase change over the interval (rad): for cos(kω t) on an interval
        of length h, θ = kωh/2.

    Returns
    -------
    cos_c, sin_c : ndarray, shape (L,)
    """
    k = np.arange(L)
    jk = bessel_j(L, theta)
    # (-1)^m for k = 2m and k = 2m + 1: the pattern + + - - + + ...
    sign = np.where((k // 2) % 2 == 0, 1.0, -1.0)
    c = np.where(k % 2 == 0, 2.0 * sign * jk, 0.0)
    c[0] = jk[0]
    s = np.where(k % 2 == 1, 2.0 * sign * jk, 0.0)
    return _readonly(c), _readonly(s)


def fourier_coefficients(
    cos: Array, sin: Array, omega: float, starts: Array, h: float, L: int
) -> Array:
    r"""Chebyshev coefficients of a matrix Fourier series on intervals [t0, t0 + h].

    On such an interval :math:`k\omega t = \phi_k + \theta_k x` with
    :math:`\theta_k = k\omega h/2` and :math:`\phi_k = k\omega t_0 + \theta_k`, so
    cos kωt = cos φ cos θx − sin φ sin θx and sin kωt = sin φ cos θx + cos φ sin θx;
    the expansions of cos θx and sin θx are cached (they depend only on L and θ).

    Parameters
    ----------
    cos, sin : ndarray, shape (H + 1, n, p)
        Fourier coefficients (as :class:`~rotorstab.floquet.FourierSeries`).
    omega : float
        2π / T (rad per time unit).
    starts : ndarray, shape (m,)
        Start times t0 of the intervals.
    h : float
        Interval length.
    L : int
        Number of Chebyshev coefficients.

    Returns
    -------
    ndarray, shape (m, n, p, L)
    """
    H = cos.shape[0] - 1
    tc = np.empty((H + 1, L))
    ts = np.empty((H + 1, L))
    for k in range(H + 1):
        tc[k], ts[k] = trig_coefficients(L, k * omega * h / 2.0)
    kk = np.arange(H + 1) * omega
    phase = np.multiply.outer(starts, kk) + kk * (h / 2.0)  # (m, H+1)
    cp, sp = np.cos(phase), np.sin(phase)
    # basis functions cos kωt and sin kωt per interval, shape (m, H+1, L)
    bc = cp[:, :, None] * tc - sp[:, :, None] * ts
    bs = sp[:, :, None] * tc + cp[:, :, None] * ts
    n, p = cos.shape[1], cos.shape[2]
    amplitudes = np.concatenate([cos, sin]).reshape(2 * (H + 1), n * p).T
    basis = np.concatenate([bc, bs], axis=1)
    return np.matmul(amplitudes, basis).reshape(-1, n, p, L)


def chebyshev_interpolate(
    func: Callable[[Array], Array],
    starts: Array,
    h: float,
    min_terms: int = 17,
    max_terms: int = 4097,
) -> Array:
    """Chebyshev coefficients of a matrix function, refined until converged.

    Samples at the Chebyshev points of the first kind on every interval and takes a
    DCT-II; doubles the number of points until the trailing eighth of the
    coefficients is below 4 machine epsilons of the largest one.

    Parameters
    ----------
    func : callable
        Maps times, shape (s,), to values, shape (s, n, p).
    starts : ndarray, shape (m,)
        Interval start times.
    h : float
        Interval length.
    min_terms, max_terms : int
        First and largest number of points per interval.

    Returns
    -------
    ndarray, shape (m, n, p, L)
        Converged coefficients (L is the number of points used).

    Raises
    ------
    ConvergenceError
        If max_terms points do not resolve the function.
    """
    # Imported here: scipy.fft costs ~0.15 s at start-up, and only callables need it.
    from scipy.fft import dct

    L = max(int(min_terms), 9)
    m = starts.shape[0]
    while True:
        x = np.cos(np.pi * (np.arange(L) + 0.5) / L)[::-1]
        t = (starts[:, None] + 0.5 * h * (x + 1.0)).ravel()
        vals = np.asarray(func(t), dtype=float)
        vals = vals.reshape(m, L, *vals.shape[1:])
        coef = dct(vals[:, ::-1], type=2, axis=1) / L
        coef[:, 0] *= 0.5
        coef = np.moveaxis(coef, 1, -1)
        scale = np.max(np.abs(coef))
        tail = np.max(np.abs(coef[..., L - max(L // 8, 2) :])) if L > 2 else 0.0
        if not np.all(np.isfinite(coef)):
            raise ConvergenceError("coefficient function returned non-finite values")
        if tail <= 4.0 * np.finfo(float).eps * max(scale, 1e-300):
            return coef
        if L >= max_terms:
            raise ConvergenceError(
                f"Chebyshev interpolation of a coefficient did not converge with {L} "
                f"points per interval (tail {tail / max(scale, 1e-300):.2e}); the "
                "coefficient may be discontinuous or not smooth"
            )
        L = min(2 * L - 1 if L % 2 else 2 * L, max_terms)


def bessel_terms(z: float, eps: float) -> int:
    r"""Smallest k with the bound :math:`(ez/2k)^k/\sqrt{2\pi k}` of J_k(z) below eps.

    An estimate of the number of Chebyshev terms needed to resolve e^{izx} on
    [−1, 1] to eps; used for first guesses of the expansion length. Arguments are
    rounded conservatively (z up to 3 digits, eps down to a power of 10) and cached.
    """
    z = abs(float(z))
    zr = float(f"{z:.2e}") * (1 + 1e-2) if z > 0 else 0.0
    digits = math.ceil(-math.log10(min(max(eps, 1e-300), 0.5)))
    return _bessel_terms(zr, digits)


def bessel_terms_many(z: NDArray[np.float64], eps: float) -> list[int]:
    """:func:`bessel_terms` of every z (the same integers), for stacks of systems.

    The 3-digit rounding of z is done with numpy: N = rint(z / 10^(e−2)) and
    N / 10^(2−e) (or N · 10^(e−2)), both exact operations on exact powers of ten, so
    the nearest double to the decimal N·10^(e−2) as the scalar's float(f"{z:.2e}")
    gives it; values near a rounding tie or a decade, and the extremes, go through
    the scalar function.
    """
    z = np.abs(np.asarray(z, dtype=float))
    with np.errstate(divide="ignore", invalid="ignore"):
        e = np.floor(np.log10(z))
        k = 2.0 - e
        small = (k >= 0) & (k <= 22)
        large = (k < 0) & (k >= -22)
        scaled = np.where(
            small, z * 10.0 ** np.where(small, k, 0.0), z / 10.0 ** np.where(large, -k, 0.0)
        )
        count = np.rint(scaled)
        rounded = np.where(
            small, count / 10.0 ** np.where(small, k, 0.0), count * 10.0 ** np.where(large, -k, 0.0)
        )
    frac = np.abs(scaled - np.floor(scaled) - 0.5)
    sure = (
        (small | large) & (z > 0) & np.isfinite(z) & (count >= 100) & (count <= 999) & (frac > 1e-6)
    )
    digits = math.ceil(-math.log10(min(max(eps, 1e-300), 0.5)))
    return [
        _bessel_terms(r * (1 + 1e-2), digits) if ok else bessel_terms(x, eps)
        for x, r, ok in zip(z.tolist(), rounded.tolist(), sure.tolist(), strict=True)
    ]


@lru_cache(maxsize=4096)
def _bessel_terms(z: float, digits: int) -> int:
    k = np.arange(1, 4000, dtype=float)
    with np.errstate(divide="ignore"):
        logb = k * np.log(max(z, 1e-300) * math.e / (2.0 * k)) - 0.5 * np.log(2 * np.pi * k)
    ok = np.flatnonzero((k > 0.5 * math.e * z) & (logb < -digits * math.log(10.0)))
    return int(k[ok[0]]) if ok.size else 4000
