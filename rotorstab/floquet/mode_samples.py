"""Φ(t) of periodic systems sampled over the period, for the Floquet mode analysis.

The mode shapes of :mod:`rotorstab.floquet.modes` need the transition matrix at
equally spaced times of the period to a few digits only: a fixed-step classical
Runge–Kutta integration gives them, all systems of a stack and all steps at once
(:func:`sampled_transitions`), with the number of samples and of steps per sample of
each system chosen from a bound of its eigenvalues (:func:`sample_count`,
:func:`sampling_keys`).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "KEY_BASE",
    "MIN_WIDTH",
    "PLANE_STATES",
    "SAMPLES",
    "harmonic_widths",
    "sample_count",
    "sample_scale",
    "sampled_transitions",
    "sampling_keys",
    "with_width",
]

Array = NDArray[np.float64]

#: Fewest samples of the periodic mode shape over the period (harmonics −8 … 7); more
#: when the system's frequencies need them (at least 4 per unit of the eigenvalue bound,
#: so that no harmonic of the mode shape aliases).
SAMPLES = 16
#: Largest h·ρ of a Runge–Kutta step, ρ a bound of the state matrix's eigenvalues. The
#: harmonic choice and the energy fractions need two or three digits, not the exponents'
#: accuracy: on single-blade points at μ = 0.2–0.8 this step moves the energy fractions
#: by at most 1.2e-4 from those of steps 8 times smaller, and no harmonic choice.
_STEP = 1.0
#: Largest state dimension whose stacked Runge–Kutta products go by planes
#: (:func:`_plane_product`): for N = 4 four times faster than stacked matmul
#: (measured, 8192 matrices); by N = 8 the N² plane operations cost more.
PLANE_STATES = 4


def sampled_transitions(
    state_matrix: Callable[[Array], Array],
    period: float,
    samples: int | None,
    scale: Array,
    *,
    planes: bool = False,
    companion: int = 0,
) -> Array:
    """Φ(t_k), t_k = kT/samples (k = 0 … samples − 1), of P systems by classical RK4.

    The RK4 step of a linear system is a matrix, S = I + h/6 (K₁ + 2K₂ + 2K₃ + K₄): all
    steps of all systems are formed at once, multiplied together in pairs down to one
    matrix per sample interval, and the samples' running product is a prefix scan — a
    few stacked matrix products instead of a loop over the steps.

    Parameters
    ----------
    state_matrix : callable
        ``state_matrix(t)`` for times t of shape (S,) returns A(t) of shape (P, S, N, N).
    period : float
        T.
    samples : int or None
        Number of sample times, a power of two; None: :func:`sample_count`.
    scale : ndarray, shape (P,)
        A bound of the eigenvalues of A(t) per system; the step is chosen so that
        h·scale ≤ 1.
    planes : bool
        Multiply entry by entry over whole (time, system) planes (:func:`_plane_product`)
        instead of numpy's stacked matmul: several times faster for many small systems
        (N ≤ 4), slower for large N. The same products up to rounding. ``state_matrix``
        then returns A(t) laid out entries first, shape (N, N, S, P).
    companion : int
        With ``planes``: n > 0 when the first n rows of A(t) are [0, I] (a second-order
        system in first-order form), whose products with A are copies of rows.

    Returns
    -------
    ndarray, shape (P, samples, N, N)
    """
    top = float(np.max(scale)) if np.size(scale) else 1.0
    if samples is None:
        samples = sample_count(period, top)
    sub = _substeps(period, samples, top)
    steps = samples * sub
    h = period / steps
    a = state_matrix(np.arange(2 * steps + 1) * (0.5 * h))  # (P, 2 steps + 1, N, N)
    if planes:
        # Entries first: (N, N, time, P), every product below over (time, P) planes.
        N, _, _, P = a.shape
        eye = np.eye(N)[:, :, None, None]
        mul, time_axis = _plane_product, 2
    else:
        P, _, N, _ = a.shape
        eye = np.eye(N)
        mul, time_axis = np.matmul, 1
    stage = mul
    if planes and companion:

        def stage(x: Array, y: Array) -> Array:  # x = A(t): rows [0, I] copy rows of y
            out = np.empty(y.shape)
            out[:companion] = y[N - companion :]
            out[companion:] = _plane_product(x[companion:], y)
            return out

    def at(x: Array, index: slice) -> Array:  # a slice of the time axis
        return x[(slice(None),) * time_axis + (index,)]

    a0, a1, a2 = at(a, slice(0, -1, 2)), at(a, slice(1, None, 2)), at(a, slice(2, None, 2))
    m1 = a0
    m2 = stage(a1, eye + 0.5 * h * m1)
    m3 = stage(a1, eye + 0.5 * h * m2)
    m4 = stage(a2, eye + h * m3)
    step = eye + (h / 6.0) * (m1 + 2.0 * (m2 + m3) + m4)  # steps along time_axis
    while step.shape[time_axis] > samples:  # later step on the left
        step = mul(at(step, slice(1, None, 2)), at(step, slice(0, None, 2)))
    # Prefix products: out[k] = step[k-1] ⋯ step[0], out[0] = I (Hillis–Steele scan).
    scan = step.copy()
    shift = 1
    while shift < samples:
        later = at(scan, slice(shift, None))
        later[...] = mul(later, at(scan, slice(None, -shift)).copy())
        shift *= 2
    out = np.empty((P, samples, N, N))
    out[:, 0] = np.eye(N)
    last = at(scan, slice(None, -1))
    out[:, 1:] = last.transpose(3, 2, 0, 1) if planes else last
    return out


def _plane_product(x: Array, y: Array) -> Array:
    """Matrix products of (I, J, …) and (J, K, …) arrays whose leading axes are the entries.

    out[i, k] = Σ_j x[i, j] y[j, k], each term a product of whole planes (the trailing
    axes): I·J numpy operations on large operands instead of one small BLAS call per
    matrix.
    """
    rows, inner = x.shape[:2]
    out = np.empty((rows, y.shape[1], *np.broadcast_shapes(x.shape[2:], y.shape[2:])))
    for i in range(rows):
        row = out[i]
        np.multiply(x[i, 0][None], y[0], out=row)
        for j in range(1, inner):
            row += x[i, j][None] * y[j]
    return out


#: Fewest harmonics (0 and 1) a system's Fourier series is analysed with: see
#: :func:`harmonic_widths`. (2 keeps the widths the sweeps' series have always had:
#: 4 for a blade, 2 or 4 in multi-blade coordinates.)
MIN_WIDTH = 2


def harmonic_widths(*series: Array) -> NDArray[np.int64]:
    """Each system's harmonics up to its last nonzero one, rounded up to a power of two.

    Stacked series of shape (P, H + 1, n, n) share H + 1 = the largest count of their
    systems; the zeros padding the others would enter a system's sums over harmonics
    (and their rounding) according to its batch-mates. The engines analyse the systems
    in sets of one width (at least :data:`MIN_WIDTH`), each system's series cut or
    padded with zeros to it (:func:`with_width`): a system's numbers are then its own.

    Returns
    -------
    ndarray of int, shape (P,)
    """
    present = np.zeros(series[0].shape[:2], dtype=bool)
    for a in series:
        present |= np.any(a != 0.0, axis=(2, 3))
    count = present.shape[1]
    own = count - np.argmax(present[:, ::-1], axis=1)  # 0 … count (all zero: count)
    own = np.where(present.any(axis=1), own, 1)
    return np.left_shift(1, np.ceil(np.log2(np.maximum(own, MIN_WIDTH))).astype(np.int64))


def with_width(a: Array, width: int) -> Array:
    """Series (P, H + 1, n, n) cut or padded with zero harmonics to ``width`` harmonics."""
    if a.shape[1] >= width:
        return a[:, :width]
    return np.pad(a, ((0, 0), (0, width - a.shape[1]), (0, 0), (0, 0)))


def sample_scale(
    damping: tuple[Array, Array], stiffness: tuple[Array, Array], radius: Array
) -> Array:
    """The eigenvalue bound of unit-mass Fourier systems that sets their sampling.

    Eigenvalues of A(t) = [[0, I], [−K(t), −C(t)]] lie within ‖A(t) − A₀‖ of those of
    the mean A₀ (up to its conditioning): ``radius`` (P,), the spectral radius of A₀,
    plus the harmonics' size (the largest row sum of their absolute values), at least 1.

    Parameters
    ----------
    damping, stiffness : tuple (cos, sin) of ndarray, shape (P, H + 1, n, n)
    radius : ndarray, shape (P,)

    Returns
    -------
    ndarray, shape (P,)
    """
    (cc, cs), (kc, ks) = damping, stiffness
    rows_c = np.concatenate([kc, cc], axis=3)  # the rows [K, C] of −A's lower half
    rows_s = np.concatenate([ks, cs], axis=3)
    harmonics = np.abs(rows_c[:, 1:]).sum(axis=(1, 3)) + np.abs(rows_s[:, 1:]).sum(axis=(1, 3))
    return np.maximum(1.0, radius + harmonics.max(axis=1))


def sample_count(period: float, scale: float) -> int:
    """Samples over the period for eigenvalues up to ``scale``: a power of two ≥ SAMPLES.

    The periodic part of a mode of frequency ω has its harmonics near ω/Ω (Ω = 2π/T);
    sampling at 4 × scale/Ω keeps them below the Nyquist harmonic with room to spare.
    """
    wanted = 4.0 * scale * period / (2.0 * math.pi)
    return max(SAMPLES, 1 << max(0, math.ceil(math.log2(max(wanted, 1.0)))))


#: :func:`sampling_keys` codes (samples, substeps) as samples · KEY_BASE + substeps.
KEY_BASE = 1 << 32


def sampling_keys(period: float, samples: int | None, scale: Array) -> NDArray[np.int64]:
    """sample_count and _substeps of each system, coded as samples · KEY_BASE + substeps.

    The same integers as the scalar functions: their ⌈log₂⌉ is taken with numpy and,
    where numpy's log₂ is within 1e-6 of an integer (the only places where it and
    math.log2 may round to different sides), with math.log2 itself.
    """
    scale = np.asarray(scale, dtype=float)
    if not np.all(np.isfinite(scale)):  # the scalar functions say what is wrong
        counts = [samples or sample_count(period, float(x)) for x in scale]
        return np.array(
            [
                k * KEY_BASE + _substeps(period, k, float(x))
                for k, x in zip(counts, scale, strict=True)
            ],
            dtype=np.int64,
        )
    if samples:
        counts = np.full(scale.shape, int(samples), dtype=np.int64)
    else:
        wanted = 4.0 * scale * period / (2.0 * math.pi)
        counts = np.maximum(SAMPLES, np.left_shift(1, _ceil_log2(wanted)))
    subs = np.left_shift(1, _ceil_log2(period / counts * scale / _STEP))
    return counts * KEY_BASE + subs


def _ceil_log2(x: Array) -> NDArray[np.int64]:
    """max(0, ⌈log₂ max(x, 1)⌉) elementwise, as math.ceil(math.log2(...)) gives it."""
    x = np.maximum(x, 1.0)
    log = np.log2(x)
    out = np.ceil(log)
    for i in np.flatnonzero(np.abs(log - np.rint(log)) < 1e-6):
        out[i] = math.ceil(math.log2(float(x[i])))
    return np.maximum(out, 0).astype(np.int64)


def _substeps(period: float, samples: int, scale: float) -> int:
    """RK4 steps per sample interval that :func:`sampled_transitions` takes."""
    return 1 << max(0, math.ceil(math.log2(max(1.0, period / samples * scale / _STEP))))
