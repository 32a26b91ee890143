r"""Floquet modes: resolved frequencies, damping ratios, mode shapes, tracking by MAC.

A Floquet exponent :math:`s = \ln(\lambda)/T` is unique only up to multiples of
:math:`i\Omega`, :math:`\Omega = 2\pi/T`: the principal branch puts its imaginary part
in :math:`(-\Omega/2, \Omega/2]`. Each branch belongs to a different split of the
Floquet solution :math:`x(t) = e^{st} p(t)` into exponential and periodic part
:math:`p(t) = \Phi(t) v e^{-st}` (v the eigenvector of Φ(T)); moving s by
:math:`ik\Omega` moves the harmonics of p by −k. The **resolved** frequency is the
branch whose periodic part has its largest harmonic at zero — the choice of Peters &
Hammond (1974), which in a constant-coefficient system (p constant, one harmonic) is
exactly the imaginary part of the eigenvalue of A.

p(t) is computed over the period from Φ(t) at ``samples`` equally spaced times (a
fixed-step classical Runge–Kutta integration of Φ' = AΦ,
:mod:`rotorstab.floquet.mode_samples`: a few digits are all the choice of harmonic
and the energy fractions need; the exponents themselves keep the accuracy of the
Floquet method; the batch engine's systems use its Chebyshev solutions instead,
:func:`batch_modes`) and the eigenvectors of Φ(T). Multipliers repeated
within rounding (identical blades in multi-blade coordinates) have no unique
eigenvectors: within such a cluster a basis is chosen whose periodic parts are each
concentrated on one harmonic and one coordinate group (:func:`_separate`).

Everything here is generic: the rotor's names for the modes are in
:mod:`rotorstab.model.modes`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rotorstab.floquet.base import FloquetResult
from rotorstab.floquet.batch import BatchFloquet
from rotorstab.floquet.mode_samples import (
    KEY_BASE,
    PLANE_STATES,
    SAMPLES,
    harmonic_widths,
    sample_count,
    sample_scale,
    sampled_transitions,
    sampling_keys,
    with_width,
)
from rotorstab.floquet.system import PeriodicSystem
from rotorstab.floquet.threads import limit_late_blas

__all__ = [
    "SAMPLES",
    "FloquetModes",
    "assign",
    "batch_modes",
    "floquet_modes",
    "fourier_modes",
    "mac",
    "modes_from_samples",
    "sample_count",
    "sampled_transitions",
]

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]

#: Multipliers closer than this (relative to the largest) form one cluster.
_CLUSTER = 1e-7


@dataclass(frozen=True)
class FloquetModes:
    r"""The Floquet modes of P systems, in the order of their exponents.

    Attributes
    ----------
    exponents : ndarray of complex, shape (P, N)
        The exponents as given (principal branch), unchanged.
    frequency : ndarray, shape (P, N)
        Resolved frequency ω = Im s + kΩ (rad per unit time: per rev for T = 2π).
    damping_ratio : ndarray, shape (P, N)
        −ν/|ν + iω| (NaN where ν = ω = 0).
    harmonic : ndarray of int, shape (P, N)
        k, the branch shift from the principal exponent.
    energy : ndarray, shape (P, N, n)
        Fraction of the periodic part's mean square in each displacement coordinate
        (rows sum to 1); for first-order systems every state is a coordinate.
    shape : ndarray of complex, shape (P, N, n)
        The displacement part of the eigenvector at t = 0 (p(0)), unit 2-norm, its
        largest entry real positive: the vector compared by :func:`mac`.
    """

    exponents: CArray
    frequency: Array
    damping_ratio: Array
    harmonic: NDArray[np.int64]
    energy: Array
    shape: CArray


def _outer_sum(x: Array, axis: int) -> Array:
    """``x.sum(axis)`` over an axis that is not the innermost, term after term.

    The order numpy sums such an axis in (so the same numbers), at a fraction of its
    cost when the rows are short.
    """
    x = np.moveaxis(x, axis, 0)
    out = x[0].copy()
    for term in x[1:]:
        out += term
    return out


def modes_from_samples(
    exponents: CArray,
    vectors: CArray,
    phis: Array,
    period: float,
    n_coordinates: int,
    groups: Sequence[Sequence[int]] | None = None,
) -> FloquetModes:
    """Resolved frequencies, damping ratios, energies and shapes from Φ(t) samples.

    Parameters
    ----------
    exponents : ndarray of complex, shape (P, N)
        Principal exponents s_j.
    vectors : ndarray of complex, shape (P, N, N)
        Column j: eigenvector of Φ(T) for exponent j.
    phis : ndarray, shape (P, K, N, N) or (P, K, n, N)
        Φ(t_k) at t_k = kT/K, or its first n (displacement) rows: the only ones used.
    period : float
        T.
    n_coordinates : int
        The first n entries of the state are the displacement coordinates.
    groups : sequence of index sequences, optional
        A partition of the coordinates used to separate repeated multipliers (default:
        each coordinate alone).

    Returns
    -------
    FloquetModes
    """
    exponents = np.asarray(exponents, dtype=complex)
    N = exponents.shape[1]
    K = phis.shape[1]
    n = n_coordinates
    t = np.arange(K) * (period / K)
    omega = 2.0 * math.pi / period
    vectors = np.array(vectors, dtype=complex)
    groups = [list(g) for g in groups] if groups is not None else [[i] for i in range(n)]
    finite = np.isfinite(exponents)
    lam = np.where(finite, np.exp(np.where(finite, exponents, 0.0) * period), np.nan)
    gap = np.abs(lam[:, :, None] - lam[:, None, :])
    gap[:, np.arange(N), np.arange(N)] = np.inf
    top = np.nanmax(np.abs(lam), axis=1, initial=0.0)
    repeated = np.flatnonzero(np.any(gap <= _CLUSTER * top[:, None, None], axis=(1, 2)))
    # Every cluster of every system, separated together by cluster size (the same
    # arithmetic for each cluster as alone: a system's modes do not depend on the others).
    by_size: dict[int, list[tuple[int, list[int]]]] = {}
    for p in repeated:
        for cluster in _clusters(exponents[p], period):
            by_size.setdefault(len(cluster), []).append((int(p), cluster))
    for jobs in by_size.values():
        ps = np.array([p for p, _ in jobs])
        index = np.array([cluster for _, cluster in jobs])  # (B, d)
        basis = np.take_along_axis(vectors[ps], index[:, None, :], axis=2)
        s = exponents[ps, index[:, 0]]
        new = _separate_many(basis, phis[ps], s, t, n, groups)
        for (p, cluster), v in zip(jobs, new, strict=True):
            vectors[p][:, cluster] = v
    # p_j(t_k) = Φ(t_k) v_j e^{-s_j t_k}, displacement rows only: (P, K, n, N)
    # One product per system over all its samples (K·n rows), not one per sample.
    P = phis.shape[0]
    shapes = (phis[:, :, :n, :].reshape(P, K * n, N) @ vectors).reshape(P, K, n, N)
    decay = np.exp(-np.where(finite, exponents, 0.0)[:, None, :] * t[None, :, None])
    shapes = shapes * decay[:, :, None, :]
    coef = np.fft.fft(shapes, axis=1) / K  # harmonic m at index m mod K
    power = _outer_sum(np.abs(coef) ** 2, axis=2)  # (P, K, N)
    harmonics = np.rint(np.fft.fftfreq(K) * K).astype(np.int64)
    # The largest harmonic; harmonics within 1e-6 of it tie (a real negative multiplier's
    # mode has equal energy at ω = ±Ω/2 by symmetry): the tie goes to the smallest |ω|,
    # then to ω ≥ 0, so that the choice does not follow rounding.
    candidate = exponents.imag[:, None, :] + harmonics[None, :, None] * omega  # (P, K, N)
    top = power.max(axis=1, keepdims=True)
    tied = power >= (1.0 - 1e-6) * top
    rank = np.where(tied, np.abs(candidate) - 1e-9 * omega * (candidate >= 0), np.inf)
    k = harmonics[np.argmin(rank, axis=1)]  # (P, N)
    frequency = exponents.imag + k * omega
    nu = exponents.real
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = -nu / np.hypot(nu, frequency)
    mean_square = _outer_sum(np.abs(shapes) ** 2, axis=1) / K  # (P, n, N): the mean
    total = mean_square.sum(axis=1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        energy = np.transpose(mean_square / total, (0, 2, 1))
    head = np.transpose(vectors[:, :n, :], (0, 2, 1))  # (P, N, n)
    norm = np.linalg.norm(head, axis=2, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        head = head / norm
    biggest = np.take_along_axis(head, np.argmax(np.abs(head), axis=2)[..., None], axis=2)
    with np.errstate(divide="ignore", invalid="ignore"):
        phase = np.where(np.abs(biggest) > 0, np.abs(biggest) / biggest, 1.0)
    bad = ~finite
    frequency[bad] = np.nan
    zeta[bad] = np.nan
    return FloquetModes(
        exponents=exponents,
        frequency=frequency,
        damping_ratio=zeta,
        harmonic=np.where(bad, 0, k),
        energy=energy,
        shape=head * phase,
    )


def _clusters(exponents: CArray, period: float) -> list[list[int]]:
    """Indices of exponents whose multipliers coincide within rounding (size ≥ 2)."""
    finite = np.isfinite(exponents)
    lam = np.where(finite, np.exp(np.where(finite, exponents, 0.0) * period), 0.0)
    top = float(np.abs(lam).max()) if lam.size else 0.0
    seen: set[int] = set()
    out = []
    for i in range(len(lam)):
        if i in seen or not finite[i]:
            continue
        near = [j for j in range(len(lam)) if finite[j] and abs(lam[j] - lam[i]) <= _CLUSTER * top]
        seen.update(near)
        if len(near) > 1:
            out.append(near)
    return out


def _separate_many(
    basis: CArray, phis: Array, s: CArray, t: Array, n: int, groups: list[list[int]]
) -> CArray:
    """:func:`_separate` of B clusters of one size d at once, shapes (B, N, d) → (B, N, d).

    ``phis`` (B, K, N, N) and ``s`` (B,) belong to each cluster's system.
    """
    d = basis.shape[2]
    K = len(t)
    decay = np.exp(-s[:, None] * t[None, :])  # (B, K)
    shapes = (phis[:, :, :n, :] @ basis[:, None]) * decay[:, :, None, None]
    coef = np.fft.fft(shapes, axis=1) / K  # (B, K, n, d)
    cells = [coef[:, :, g, :] for g in groups]
    forms = np.concatenate(
        [c.conj().transpose(0, 1, 3, 2) @ c for c in cells], axis=1
    )  # (B, cells, d, d): cell order (group, harmonic) as in _separate
    total = forms.sum(axis=1)
    w, u = np.linalg.eigh(0.5 * (total + total.conj().transpose(0, 2, 1)))
    keep = w.min(axis=1) <= 1e-14 * np.maximum(w.max(axis=1), 1e-300)
    out = basis.copy()
    go = np.flatnonzero(~keep)
    if go.size == 0:
        return out
    white = u[go] / np.sqrt(w[go])[:, None, :]
    wh = white.conj().transpose(0, 2, 1)
    forms = wh[:, None] @ forms[go] @ white[:, None]
    G = go.size
    rows = np.arange(G)
    chosen: list[CArray] = []
    space = np.broadcast_to(np.eye(d, dtype=complex), (G, d, d)).copy()
    for _ in range(d):
        sh = space.conj().transpose(0, 2, 1)
        reduced = sh[:, None] @ forms @ space[:, None]  # (G, cells, d', d')
        # Only cells that can hold the largest eigenvalue are decomposed: the forms are
        # positive semidefinite, so a cell's largest eigenvalue lies between its trace
        # / d' and its trace. The others (most harmonics hold no energy) cannot win, and
        # leaving them out changes no result (each matrix's eigh is its own).
        trace = np.einsum("gcii->gc", reduced).real
        bound = trace.max(axis=1, keepdims=True) / reduced.shape[-1]
        g_idx, c_idx = np.nonzero(trace >= bound * (1.0 - 1e-9))
        values, vecs = np.linalg.eigh(reduced[g_idx, c_idx])
        top = np.full(trace.shape, -np.inf)
        top[g_idx, c_idx] = values[:, -1]
        cell = np.argmax(top, axis=1)
        flat = np.full(trace.shape, -1)
        flat[g_idx, c_idx] = np.arange(len(g_idx))
        x = (space @ vecs[flat[rows, cell]][:, :, -1:])[:, :, 0]  # (G, d)
        chosen.append(x)
        if space.shape[2] == 1:
            break
        rest = space - x[:, :, None] * (x.conj()[:, None, :] @ space)
        left = np.linalg.svd(rest, full_matrices=False)[0]
        space = left[:, :, : space.shape[2] - 1]
    new = basis[go] @ white @ np.stack(chosen, axis=2)
    out[go] = new / np.linalg.norm(new, axis=1, keepdims=True)
    return out


def _separate(
    basis: CArray, phis: Array, s: complex, t: Array, n: int, groups: list[list[int]]
) -> CArray:
    """A basis of an eigenspace whose periodic parts each sit on one harmonic and group.

    The eigenspace of a repeated multiplier holds modes of different resolved
    frequencies (exponents that differ by whole multiples of Ω) and, for identical
    subsystems, of different coordinate groups; an eigen-solver returns an arbitrary
    mixture. For each (harmonic, group) cell the energy is a Hermitian form in the
    basis coefficients; the cell whose form has the largest Rayleigh quotient against
    the total energy gives the first vector, and so on in the complement (greedy
    generalized eigenvectors).
    """
    K = len(t)
    d = basis.shape[1]
    shapes = np.einsum("kab,bj->kaj", phis[:, :n, :], basis) * np.exp(-s * t)[:, None, None]
    coef = np.fft.fft(shapes, axis=0) / K  # (K, n, d)
    cells = [coef[:, g, :].reshape(K, len(g), d) for g in groups]
    forms = np.array([[c[m].conj().T @ c[m] for m in range(K)] for c in cells]).reshape(-1, d, d)
    total = forms.sum(axis=0)
    # Whiten by the total energy: the cell forms then sum to the identity.
    w, u = np.linalg.eigh(0.5 * (total + total.conj().T))
    if w.min() <= 1e-14 * max(w.max(), 1e-300):
        return basis
    white = u / np.sqrt(w)
    forms = white.conj().T @ forms @ white
    chosen: list[CArray] = []
    space = np.eye(d, dtype=complex)
    for _ in range(d):
        reduced = space.conj().T @ forms @ space
        values, vecs = np.linalg.eigh(reduced)
        cell = int(np.argmax(values[:, -1]))
        x = space @ vecs[cell][:, -1]
        chosen.append(x)
        # The complement of x within the remaining space.
        rest = space - np.outer(x, x.conj() @ space)
        if space.shape[1] == 1:
            break
        left = np.linalg.svd(rest, full_matrices=False)[0]
        space = left[:, : space.shape[1] - 1]
    new = basis @ white @ np.array(chosen).T
    return new / np.linalg.norm(new, axis=0)


def floquet_modes(
    system: PeriodicSystem,
    result: FloquetResult,
    *,
    groups: Sequence[Sequence[int]] | None = None,
    samples: int | None = None,
) -> FloquetModes:
    """The Floquet modes of one system, in the order of ``result.exponents``.

    Parameters
    ----------
    system : PeriodicSystem
        The system ``result`` was computed for.
    result : FloquetResult
        Its Floquet analysis (Φ(T) and the exponents).
    groups : sequence of index sequences, optional
        Coordinate groups for separating repeated multipliers (see
        :func:`modes_from_samples`).
    samples : int, optional
        Samples of the periodic mode shape over the period (a power of two; default
        :func:`sample_count`).

    Returns
    -------
    FloquetModes
        With P = 1 (index ``[0]`` of each field for this system).

    Examples
    --------
    A constant system: the resolved frequency is the eigenvalue's imaginary part,
    here 1.3 per rev although the principal branch says 0.3.

    >>> import numpy as np
    >>> from rotorstab import PeriodicSystem, floquet
    >>> sys = PeriodicSystem.from_second_order(np.eye(1), [[0.2]], [[1.3**2 + 0.01]], 2 * np.pi)
    >>> r = floquet(sys)
    >>> round(float(r.exponents.imag[0]), 6), round(float(floquet_modes(sys, r).frequency[0, 0]), 6)
    (0.3, 1.3)
    """
    T = float(result.period)
    lam, vec = np.linalg.eig(np.asarray(result.ftm, dtype=float))
    vectors = vec[:, _match(np.asarray(result.multipliers), lam)]
    n = system.n if system.order == 2 else system.state_dim

    def state_matrix(times: Array) -> Array:
        return np.asarray(system.state_matrix(times), dtype=float)[None]

    probe = system.state_matrix(np.linspace(0.0, T, 17))
    scale = np.array([max(1.0, float(np.abs(np.linalg.eigvals(probe)).max()))])
    phis = sampled_transitions(state_matrix, T, samples, scale)
    return modes_from_samples(result.exponents[None], vectors[None], phis, T, n, groups)


def fourier_modes(
    damping: tuple[Array, Array],
    stiffness: tuple[Array, Array],
    period: float,
    exponents: CArray,
    vectors: CArray,
    *,
    samples: int | None = None,
    groups: Sequence[Sequence[int]] | None = None,
) -> FloquetModes:
    """The Floquet modes of P unit-mass second-order Fourier systems at once.

    The stacked counterpart of :func:`floquet_modes` for
    :func:`rotorstab.floquet.batch.direct_fourier_batch` (same arguments for the
    coefficients; its ``exponents`` and ``vectors``).

    Parameters
    ----------
    damping, stiffness : tuple (cos, sin) of ndarray, shape (P, H + 1, n, n)
    period : float
    exponents : ndarray of complex, shape (P, 2n)
    vectors : ndarray of complex, shape (P, 2n, 2n)
    samples : int, optional
    groups : sequence of index sequences, optional
        Coordinate groups for separating repeated multipliers (see
        :func:`modes_from_samples`).

    Returns
    -------
    FloquetModes
    """
    cc, cs = (np.asarray(a, dtype=float) for a in damping)
    kc, ks = (np.asarray(a, dtype=float) for a in stiffness)
    exponents = np.asarray(exponents)
    vectors = np.asarray(vectors)
    # Each system with its own number of harmonics (see harmonic_widths).
    widths = harmonic_widths(cc, cs, kc, ks)
    parts = []
    for w in np.unique(widths).tolist():
        which = np.flatnonzero(widths == w)
        cut = [with_width(a[which], w) for a in (cc, cs, kc, ks)]
        parts.append((which, _fourier_modes(
            *cut, period, exponents[which], vectors[which], samples, groups,
        )))  # fmt: skip
    return _merged(parts, cc.shape[0])


def _fourier_modes(
    cc: Array,
    cs: Array,
    kc: Array,
    ks: Array,
    period: float,
    exponents: CArray,
    vectors: CArray,
    samples: int | None,
    groups: Sequence[Sequence[int]] | None,
) -> FloquetModes:
    """:func:`fourier_modes` of systems whose series have one width."""
    P, H1, n, _ = cc.shape
    omega = 2.0 * math.pi / period
    # Coefficient and state-matrix rows [-K, -C] together: one einsum per time grid.
    rows_c = -np.concatenate([kc, cc], axis=3)  # (P, H+1, n, 2n)
    rows_s = -np.concatenate([ks, cs], axis=3)
    rows = np.concatenate([rows_c, rows_s], axis=1).reshape(P, 2 * H1, 2 * n * n)

    planes = 2 * n <= PLANE_STATES

    def state_matrix(times: Array, which: NDArray[np.intp]) -> Array:
        angle = np.multiply.outer(times, np.arange(H1) * omega)
        trig = np.concatenate([np.cos(angle), np.sin(angle)], axis=1)  # (S, 2(H+1))
        lower = trig @ rows[which]  # (P', S, n·2n)
        if planes:  # entries first (sampled_transitions' planes)
            a = np.zeros((2 * n, 2 * n, len(times), len(which)))
            a[:n, n:] = np.eye(n)[:, :, None, None]
            a[n:] = lower.transpose(2, 1, 0).reshape(n, 2 * n, len(times), len(which))
            return a
        a = np.zeros((len(which), len(times), 2 * n, 2 * n))
        a[:, :, :n, n:] = np.eye(n)
        a[:, :, n:, :] = lower.reshape(len(which), len(times), n, 2 * n)
        return a

    mean = np.zeros((P, 2 * n, 2 * n))
    mean[:, :n, n:] = np.eye(n)
    mean[:, n:, :] = rows_c[:, 0]
    radius = np.abs(np.linalg.eigvals(mean)).max(axis=1)
    scale = sample_scale((cc, cs), (kc, ks), radius)
    # Systems are integrated in sets that share their own sample count and step, so
    # that a system's modes do not depend on which systems share its stack.
    keys = sampling_keys(period, samples, scale)  # (samples, substeps) per system
    parts = []
    for key in dict.fromkeys(keys.tolist()):
        which = np.flatnonzero(keys == key)
        phis = sampled_transitions(
            lambda times, which=which: state_matrix(times, which),
            period,
            key // KEY_BASE,
            scale[which],
            planes=planes,
            companion=n,
        )
        parts.append(
            (which, modes_from_samples(exponents[which], vectors[which], phis, period, n, groups))
        )
    return _merged(parts, P)


def batch_modes(
    damping: tuple[Array, Array],
    stiffness: tuple[Array, Array],
    period: float,
    result: BatchFloquet,
    systems: NDArray[np.intp],
    *,
    groups: Sequence[Sequence[int]] | None = None,
) -> FloquetModes:
    """The Floquet modes of the systems ``systems`` of a batch Floquet analysis.

    From the Φ(t) samples of the accepted Chebyshev solutions where
    :func:`~rotorstab.floquet.batch.direct_fourier_batch` made them (``mode_samples``),
    else (systems done by the matrix exponential) by :func:`fourier_modes`' Runge–Kutta
    sampling; each set of one sample count together, so a system's modes are its own.

    Parameters
    ----------
    damping, stiffness : tuple (cos, sin) of ndarray, shape (P, H + 1, n, n)
        The series ``result`` was computed for.
    period : float
    result : BatchFloquet
    systems : ndarray of int, shape (S,)
        Indices into the P systems.
    groups : sequence of index sequences, optional
        See :func:`modes_from_samples`.

    Returns
    -------
    FloquetModes
        With S systems, in the order of ``systems``.
    """
    n = damping[0].shape[2]
    S = len(systems)
    parts: list[tuple[NDArray[np.intp], FloquetModes]] = []
    left = np.ones(S, dtype=bool)
    where = np.full(result.ftm.shape[0], -1)
    for indices, phis in (result.samples or {}).values():
        where[indices] = np.arange(len(indices))
        mine = np.flatnonzero(where[systems] >= 0)
        if mine.size:
            chosen = systems[mine]
            parts.append((mine, modes_from_samples(
                result.exponents[chosen], result.vectors[chosen], phis[where[chosen]],
                period, n, groups,
            )))  # fmt: skip
            left[mine] = False
        where[indices] = -1
    rest = np.flatnonzero(left)
    if rest.size:
        chosen = systems[rest]
        parts.append((rest, fourier_modes(
            (damping[0][chosen], damping[1][chosen]), (stiffness[0][chosen], stiffness[1][chosen]),
            period, result.exponents[chosen], result.vectors[chosen], groups=groups,
        )))  # fmt: skip
    return _merged(parts, S)


def _merged(parts: list[tuple[NDArray[np.intp], FloquetModes]], P: int) -> FloquetModes:
    """One FloquetModes of P systems from parts (their positions, their modes)."""
    if len(parts) == 1:
        return parts[0][1]
    fields = {}
    for name in ("exponents", "frequency", "damping_ratio", "harmonic", "energy", "shape"):
        first = getattr(parts[0][1], name)
        out = np.empty((P, *first.shape[1:]), dtype=first.dtype)
        for which, part in parts:
            out[which] = getattr(part, name)
        fields[name] = out
    return FloquetModes(**fields)


def _match(wanted: CArray, found: CArray) -> NDArray[np.intp]:
    """For each wanted eigenvalue, the index of a distinct nearest found one."""
    from scipy.optimize import linear_sum_assignment

    limit_late_blas()  # scipy.optimize loads scipy.linalg

    cost = np.abs(wanted[:, None] - found[None, :])
    cost = np.where(np.isfinite(cost), cost, 1e300)
    rows, cols = linear_sum_assignment(cost)
    out = np.empty(len(wanted), dtype=np.intp)
    out[rows] = cols
    return out


def mac(a: CArray, b: CArray) -> Array:
    r"""Modal assurance criterion between the rows of a (I, n) and of b (J, n).

    :math:`\mathrm{MAC}_{ij} = |a_i^H b_j|^2 / (\|a_i\|^2 \|b_j\|^2)`, in [0, 1]: 1 for
    parallel vectors (any complex scale), 0 for orthogonal ones.
    """
    a = np.atleast_2d(np.asarray(a, dtype=complex))
    b = np.atleast_2d(np.asarray(b, dtype=complex))
    num = np.abs(a.conj() @ b.T) ** 2
    den = np.outer((np.abs(a) ** 2).sum(axis=1), (np.abs(b) ** 2).sum(axis=1))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 0, num / den, 0.0)


def assign(cost: Array) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """The optimal one-to-one assignment of rows to columns (least total cost).

    Wraps :func:`scipy.optimize.linear_sum_assignment` (rectangular costs allowed:
    the smaller side is assigned completely).
    """
    from scipy.optimize import linear_sum_assignment

    limit_late_blas()  # scipy.optimize loads scipy.linalg

    rows, cols = linear_sum_assignment(np.where(np.isfinite(cost), cost, 1e6))
    return rows, cols
