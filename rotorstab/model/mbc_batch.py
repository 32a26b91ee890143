"""Multi-blade (MBC) Fourier series of many operating points at once.

The stacked counterpart of :func:`rotorstab.model.multiblade.mbc_series` for sweeps:
the blade series of P points (:func:`rotorstab.model.batch.blade_series_batch`, unit
mass) are turned into the nonrotating damping and stiffness of b identical blades,

    C_NR = L⁻¹(2L' + C_b L),   K_NR = L⁻¹(L'' + C_b L' + K_b L)   (each L ⊗ I₂),

sampled on a uniform azimuth grid fine enough to hold the product's harmonics exactly
(no aliasing) and transformed back by one FFT. With exact inertia the blade series
are already M⁻¹C and M⁻¹K of the constant blade mass M; since every blade has the
same M, M_NR = I_b ⊗ M commutes with the transformation and the formulas above give
M_NR⁻¹C_NR and M_NR⁻¹K_NR: a unit-mass system with the transition matrix of the
scalar path's.

Identical blades make the nonrotating coefficients repeat r times per revolution,
r = b for odd b and b/2 for even b (only harmonics that are multiples of r are
present). The series are returned over that reduced period 2π/r, harmonic j standing
for ψ-harmonic j·r; each point is checked for it (the other harmonics must be at
rounding level), and a point that fails is reported, not guessed.

Each point is transformed with its own number of blade harmonics (its last nonzero
one, rounded up to a power of two: :func:`~rotorstab.floquet.mode_samples.harmonic_widths`,
at least the rigid blade's 4), on the sample grid that number sets, in sets of one
width: with elastic coupling the blade series of a stack end at different harmonics,
and a grid (and sums over harmonics) set by the stack's widest would make a point's
numbers depend on its batch-mates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rotorstab.floquet.mode_samples import harmonic_widths, with_width
from rotorstab.model.batch import BLADE_SAMPLES, BladeSeriesBatch
from rotorstab.model.multiblade import _kron_i2, _sandwich, mbc_transform
from rotorstab.model.perturbation import NOISE_RTOL

__all__ = ["MbcSeriesBatch", "mbc_repeats", "mbc_series_batch"]

TWO_PI = 2.0 * math.pi
Array = NDArray[np.float64]
#: Fewest blade harmonics a point is transformed with: the rigid blade's 0…3 (its
#: series' full width, so that points without elastic coupling keep the grid they
#: have always had).
MIN_BLADE_WIDTH = BLADE_SAMPLES // 2


def mbc_repeats(blades: int) -> int:
    """How many times per revolution the MBC coefficients of b identical blades repeat.

    >>> [mbc_repeats(b) for b in (1, 2, 3, 4, 5, 6)]
    [1, 1, 3, 2, 5, 3]
    """
    return blades if blades % 2 else max(blades // 2, 1)


@dataclass(frozen=True)
class MbcSeriesBatch:
    """Nonrotating damping and stiffness of P points over the reduced period.

    Attributes
    ----------
    damping_cos, damping_sin, stiffness_cos, stiffness_sin : ndarray, shape (P, J + 1, 2b, 2b)
        Harmonics j = 0…J of C_NR and K_NR in the time t ∈ [0, 2π/r) (harmonic j is
        cos(j r ψ), sin(j r ψ)); coordinates in the order of
        :func:`~rotorstab.model.multiblade.mbc_coordinates`, unit mass.
    repeats : int
        r; :attr:`period` = 2π/r.
    valid : ndarray of bool, shape (P,)
        Finite, and every harmonic that is not a multiple of r at rounding level.
    """

    damping_cos: Array
    damping_sin: Array
    stiffness_cos: Array
    stiffness_sin: Array
    repeats: int
    valid: NDArray[np.bool_]

    @property
    def period(self) -> float:
        """The reduced period 2π/r (rad of azimuth)."""
        return TWO_PI / self.repeats

    def full_period(self) -> tuple[tuple[Array, Array], tuple[Array, Array]]:
        """((C cos, C sin), (K cos, K sin)) over the full period 2π, shape (P, rJ + 1, 2b, 2b)."""
        r = self.repeats
        out = []
        for a in (self.damping_cos, self.damping_sin, self.stiffness_cos, self.stiffness_sin):
            full = np.zeros((a.shape[0], r * (a.shape[1] - 1) + 1, *a.shape[2:]))
            full[:, ::r] = a
            out.append(full)
        return (out[0], out[1]), (out[2], out[3])


def _values(cos: Array, sin: Array, psi: Array) -> Array:
    """Blade series (P, H + 1, 2, 2) at azimuths ψ (M,) → (P, M, 2, 2)."""
    k = np.multiply.outer(psi, np.arange(cos.shape[1]))
    return np.einsum("mh,phij->pmij", np.cos(k), cos) + np.einsum("mh,phij->pmij", np.sin(k), sin)


def mbc_series_batch(series: BladeSeriesBatch, blades: int) -> MbcSeriesBatch:
    """The MBC series of b identical blades for every point of a blade-series stack.

    Parameters
    ----------
    series : BladeSeriesBatch
        Unit-mass blade series of P points, harmonics 0…H, period 2π.
    blades : int
        b ≥ 1 (b = 1 gives the blade system itself).

    Returns
    -------
    MbcSeriesBatch
        Over the reduced period 2π/r (:func:`mbc_repeats`), J = ⌊(W − 1 + 2⌊b/2⌋)/r⌋ for
        the largest of the points' blade widths W (powers of two ≥ :data:`MIN_BLADE_WIDTH`);
        a point's harmonics beyond its own are zero.
    """
    b = int(blades)
    cc, cs = series.damping_cos, series.damping_sin
    kc, ks = series.stiffness_cos, series.stiffness_sin
    widths = np.maximum(harmonic_widths(cc, cs, kc, ks), MIN_BLADE_WIDTH)
    parts = []
    for w in np.unique(widths).tolist():
        idx = np.flatnonzero(widths == w)
        cut = [with_width(a[idx], w) for a in (cc, cs, kc, ks)]
        parts.append((idx, _mbc_series(*cut, b)))
    if len(parts) == 1:
        return parts[0][1]
    top = max(part.damping_cos.shape[1] for _, part in parts)
    P, n = cc.shape[0], 2 * b
    merged = {
        name: np.zeros((P, top, n, n))
        for name in ("damping_cos", "damping_sin", "stiffness_cos", "stiffness_sin")
    }
    valid = np.zeros(P, dtype=bool)
    for idx, part in parts:
        for name, out in merged.items():
            a = getattr(part, name)
            out[idx, : a.shape[1]] = a
        valid[idx] = part.valid
    return MbcSeriesBatch(**merged, repeats=mbc_repeats(b), valid=valid)


def _mbc_series(cc: Array, cs: Array, kc: Array, ks: Array, b: int) -> MbcSeriesBatch:
    """:func:`mbc_series_batch` of points that share the blade harmonics 0…H (given)."""
    P, H1 = cc.shape[:2]
    # L has harmonics up to ⌊(b − 1)/2⌋ (its differential column does not depend on ψ),
    # so the products have degree ≤ H + 2⌊b/2⌋; more than twice that many samples
    # resolve them exactly. The count depends only on (H, b), which the caller makes
    # each point's own.
    degree = (H1 - 1) + 2 * (b // 2)
    samples = 1 << (2 * degree + 1).bit_length()
    psi = TWO_PI * np.arange(samples) / samples
    lmat, dl, ddl, linv = mbc_transform(psi, b)
    psi_k = (psi[:, None] + TWO_PI * np.arange(b) / b).ravel()
    ck = _values(cc, cs, psi_k).reshape(P * samples, b, 2, 2)
    kk = _values(kc, ks, psi_k).reshape(P * samples, b, 2, 2)

    def tile(x: Array) -> Array:
        return np.broadcast_to(x, (P, *x.shape)).reshape(P * samples, b, b)

    lt, dlt, linvt = tile(lmat), tile(dl), tile(linv)
    c_nr = _kron_i2(2.0 * linv @ dl)[None] + _sandwich(linvt, ck, lt).reshape(
        P, samples, 2 * b, 2 * b
    )
    k_nr = _kron_i2(linv @ ddl)[None] + (
        _sandwich(linvt, ck, dlt) + _sandwich(linvt, kk, lt)
    ).reshape(P, samples, 2 * b, 2 * b)
    both = np.concatenate([c_nr, k_nr], axis=3)  # (P, S, 2b, 4b)
    spec = np.fft.rfft(both, axis=1) / samples
    half = samples // 2
    cos = 2.0 * spec.real[:, :half]
    sin = -2.0 * spec.imag[:, :half]
    cos[:, 0] = spec.real[:, 0]
    sin[:, 0] = 0.0
    # Rounding noise of the FFT is set to zero point by point (as exact_series does).
    scale = np.maximum(np.abs(both).max(axis=(1, 2, 3)), np.finfo(float).tiny)
    noise = NOISE_RTOL * scale[:, None, None, None]
    cos[np.abs(cos) <= noise] = 0.0
    sin[np.abs(sin) <= noise] = 0.0
    r = mbc_repeats(b)
    off = np.ones(half, dtype=bool)
    off[::r] = False
    stray = np.maximum(
        np.abs(cos[:, off]).max(axis=(1, 2, 3), initial=0.0),
        np.abs(sin[:, off]).max(axis=(1, 2, 3), initial=0.0),
    )
    valid = np.isfinite(scale) & np.all(np.isfinite(both), axis=(1, 2, 3)) & (stray == 0.0)
    top = degree // r + 1
    cos, sin = cos[:, ::r][:, :top], sin[:, ::r][:, :top]
    n = 2 * b
    return MbcSeriesBatch(
        damping_cos=np.ascontiguousarray(cos[..., :n]),
        damping_sin=np.ascontiguousarray(sin[..., :n]),
        stiffness_cos=np.ascontiguousarray(cos[..., n:]),
        stiffness_sin=np.ascontiguousarray(sin[..., n:]),
        repeats=r,
        valid=valid,
    )
