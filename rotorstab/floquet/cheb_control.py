"""Accuracy control of the Chebyshev methods: error estimates and the choice of q.

``tol`` is the target absolute error of the real parts of the exponents. The control
loop :func:`control` picks the number of terms q (and of subintervals) of a
:class:`Discretization`: a first guess from the bandwidth of the solution (Bessel
bounds), a first solution accepted outright when its coefficient tail is tiny, and
otherwise comparisons of successive resolutions (see :mod:`rotorstab.floquet.cheb`).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from rotorstab.errors import ConvergenceError
from rotorstab.floquet.base import Transition
from rotorstab.floquet.cheb_solve import chain
from rotorstab.floquet.chebyshev import bessel_terms, bessel_terms_many
from rotorstab.floquet.estimates import (
    RESOLVED,
    change_of,
    cluster_error,
    fro_norm,
    log_shift,
    pieces_for_decay,
)
from rotorstab.floquet.lapack import eig_condition

__all__ = [
    "SAFETY",
    "Discretization",
    "control",
    "exponent_error",
    "exponent_error_and_eigenvalues",
]

Array = NDArray[np.float64]

#: The estimated exponent error is driven below SAFETY * tol (the estimate itself is
#: conservative: it credits the better solution with at most a factor 10).
SAFETY = 0.5
_EPS = float(np.finfo(float).eps)
#: A first comparison is believed only if the tail estimate is within this factor.
_CORROBORATION = 1e3
#: Largest q tried on one subinterval before the interval is split instead.
_MAX_TERMS = 160
_MIN_TERMS = 6
_MAX_ITER = 12
#: Most subintervals tried when only ``terms`` is fixed.
_MAX_SPLIT = 256


class Discretization:
    """A system prepared for one formulation: solve(q, m) -> (phis, coefficients)."""

    units: int
    bandwidth: float

    def solve(self, q: int, m: int) -> tuple[Array, Array]:
        """Φ on each of m equal subintervals and the solution coefficients, q terms each."""
        raise NotImplementedError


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
        −ln(1 − r_i) / t_end with r_i = min(κ_i δ, 2√(‖Φ‖ δ)) / |λ_i| (≈ r_i / t_end;
        ``inf`` once r_i ≥ 1, when the error could annihilate λ_i), κ_i the eigenvalue
        condition number.
    """
    return exponent_error_and_eigenvalues(phi, dphi, t_end)[0]


def exponent_error_and_eigenvalues(
    phi: Array, dphi: float, t_end: float
) -> tuple[float, NDArray[np.complex128]]:
    """:func:`exponent_error` and the eigenvalues of Φ, from one eigen-decomposition."""
    lam, kappa = eig_condition(phi)
    if dphi == 0.0:
        return 0.0, lam
    if not math.isfinite(dphi):
        return math.inf, lam
    mod = np.abs(lam)
    top = mod.max()
    if not top > 0:
        return math.inf, lam
    sel = mod >= RESOLVED * top
    norm = fro_norm(phi)  # Frobenius: an upper bound of the 2-norm, and cheap
    # A defective eigenvalue (κ = inf) keeps the Hölder bound 2√(‖Φ‖δ).
    dl = np.minimum(kappa[sel] * dphi, 2.0 * (math.sqrt(norm) * math.sqrt(dphi)))
    err = log_shift(float(np.max(dl / mod[sel]))) / t_end
    return max(err, cluster_error(lam, kappa, float(norm), dphi, t_end)), lam


def _terms_for(bandwidth: float, h: float, target: float) -> int:
    # The Bessel bound is pessimistic for the solution (measured: by ~6 terms on the
    # trig-polynomial and Mathieu cases); the control loop adds terms when needed.
    return max(bessel_terms(bandwidth * h / 2.0, target) - 4, _MIN_TERMS)


def _terms_for_many(bandwidth: NDArray[np.float64], h: float, target: float) -> list[int]:
    """:func:`_terms_for` of every bandwidth (the same integers)."""
    return [max(k - 4, _MIN_TERMS) for k in bessel_terms_many(bandwidth * h / 2.0, target)]


def _comparison_terms(q: int) -> int:
    """Terms q − Δ of the comparison solution (Δ even: even and odd terms decay apart)."""
    return max(q - 2 * max(1, round(q / 12)), 2)


def _first_terms(units: int, bandwidth: float, h: float, target: float) -> int:
    """The first q tried on subintervals of length h."""
    q = _terms_for(bandwidth, h, target)
    if units * q < 120:
        # Small systems: a generous first guess is cheaper than a second solve.
        q += 6
    return q


def _solve_cost(units: int, q: int, m: int) -> float:
    """Modelled cost of the first solve and its comparison on m subintervals.

    LU + assembly + a fixed per-subinterval overhead, in units of the LU flop count;
    the weights are a least-squares fit of measured run times of cheb_fourier's solve
    (n = 10, q = 8…48, m = 1…8; within ±20 %).
    """
    cost = 0.0
    for terms in (q, _comparison_terms(q)):
        size = units * terms
        cost += m * (size**3 / 3.0 + 46.0 * size * size + 3.8e5)
    return cost


#: More subintervals must promise at least this saving over one: a single interval
#: takes LAPACK's unstacked path and needs no chaining, which the model does not see.
_SPLIT_GAIN = 0.7


@lru_cache(maxsize=4096)
def _choose_subintervals(units: int, bandwidth: float, t_end: float, target: float) -> int:
    q1 = _first_terms(units, bandwidth, t_end, target)
    one = _solve_cost(units, q1, 1) if q1 <= _MAX_TERMS else math.inf
    best, best_cost = 1, _SPLIT_GAIN * one
    for m in (2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64):
        if _solve_cost(units, _MIN_TERMS, m) > best_cost:
            break  # even the fewest terms cost more from here on
        q = _first_terms(units, bandwidth, t_end / m, target / m)
        if q > _MAX_TERMS:
            continue
        cost = _solve_cost(units, q, m)
        if cost < best_cost:
            best, best_cost = m, cost
    return best


#: Most rows of one subinterval's linear system the loop solves (q terms × units):
#: 20,000 rows is a 3 GB matrix.
MAX_SOLVE_ROWS = 20_000


def _solve(disc: Discretization, q: int, m: int) -> tuple[Array, Array]:
    """``disc.solve(q, m)``, refused (ConvergenceError) beyond :data:`MAX_SOLVE_ROWS`."""
    if q * disc.units > MAX_SOLVE_ROWS:
        raise ConvergenceError(
            f"the Chebyshev expansion would need {q} terms per subinterval for "
            f"{disc.units} unknown functions ({q * disc.units} rows, at most "
            f"{MAX_SOLVE_ROWS}): the coefficients vary too fast or are too large for it; "
            "an integrator (method dop853 or radau) takes such a system"
        )
    return disc.solve(q, m)


def control(
    disc: Discretization,
    t_end: float,
    tol: float,
    terms: int | None,
    subintervals: int | None,
) -> Transition:
    """Φ(t_end) of ``disc`` to the accuracy ``tol`` (the module docstring's loop).

    ``terms`` and ``subintervals`` fix the resolution when given; ``terms`` alone fixes
    q and doubles the subintervals (from one) until the tail estimate meets the target.
    """
    target = SAFETY * tol
    if terms is not None:
        # The caller fixed q: the tail estimate of each solve is reported. With the
        # subintervals left free, they are doubled until it meets the target (q terms
        # on shorter pieces; `terms: 24` alone used to stop at 2.6e-7 for tol 1e-9).
        m = subintervals or 1
        while True:
            phis, coef = _solve(disc, terms, m)
            phi = phis[0] if m == 1 else chain(phis)
            if not np.isfinite(phi).all():
                raise ConvergenceError("the Chebyshev system could not be solved (non-finite Φ)")
            err, lam = _tail_error(phi, phis, coef, t_end)
            if subintervals is not None or err <= target or 2 * m > _MAX_SPLIT:
                return Transition(
                    phi=phi,
                    work={"terms": int(terms), "subintervals": int(m)},
                    error_estimate=err,
                    eigenvalues=lam,
                )
            m *= 2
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
        q = _first_terms(disc.units, disc.bandwidth, t_end / m, phi_target / m)
    previous = math.inf
    stalled = False
    last: tuple[int, int, Array] | None = None
    for _ in range(_MAX_ITER):
        phis, coef = _solve(disc, q, m)
        phi = chain(phis)
        if subintervals is None and np.all(np.isfinite(phi)):
            pieces = pieces_for_decay(phi, m)
            if pieces > m:
                # Everything decays too fast for one solve per subinterval to keep its
                # relative accuracy: more subintervals, and start afresh on them.
                m = pieces
                q = _first_terms(disc.units, disc.bandwidth, t_end / m, phi_target / m)
                last, previous, stalled = None, math.inf, False
                continue
        if last is None and terms is None:
            accepted = _accept_by_tail(phi, phis, coef, t_end, target, q, m)
            if accepted is not None:
                return accepted
        fresh = not (last is not None and last[1] == m and last[0] < q)
        if not fresh:
            # The previous, coarser solution is the comparison: no extra solve.
            qc, phi_c = last[0], last[2]
        else:
            qc = _comparison_terms(q)
            phi_c = chain(_solve(disc, qc, m)[0])
        if not (np.all(np.isfinite(phi)) and np.all(np.isfinite(phi_c))):
            raise ConvergenceError("the Chebyshev system could not be solved (non-finite Φ)")
        last = (q, m, phi)
        diff = change_of(phi, phi_c, t_end)
        tail, floor, envelope = _coefficient_tail(coef)
        slope = _decay_slope(envelope)
        # The difference is about the error of the q − Δ solution. If the errors fall
        # geometrically, by ρ = exp(Δ·slope) over the Δ terms (the observed coefficient
        # decay), the q solution's error is diff·ρ/(1 − ρ): credited at most 10× when
        # the decay is fast, and above diff when it is slow (ρ > 1/2; at most 9×).
        rho = min(math.exp(min(q - qc, 4) * slope), 0.9)
        err = diff * max(rho / (1.0 - rho), 0.1)
        work = {"terms": int(q), "subintervals": int(m)}
        # The rounding floor: the coefficients are there, or the difference has stopped
        # shrinking twice running. Once is not enough: two coarse solutions can agree
        # by chance before the expansion converges (seen on a random 3-dof system:
        # q = 22 and 26 agreed, q = 34 did not, and q = 48 met tol = 1e-8).
        stalling = diff >= 0.5 * previous
        at_floor = bool(np.all(tail <= floor)) or (stalling and stalled)
        corroborated = True
        if err <= target and fresh and not at_floor and terms is None:
            # q and q − Δ can also agree by chance before the expansion converges
            # (seen on random systems: both off by ~2e-4, agreeing to 2e-5). Their
            # coefficient tail must then not say otherwise by more than _CORROBORATION
            # (it overstates the error 10–10⁴ times when they have converged, measured:
            # a converged pair held back costs one refinement, not accuracy).
            corroborated = _tail_error(phi, phis, coef, t_end)[0] <= _CORROBORATION * target
        if corroborated and (
            err <= target or at_floor or (terms is not None and subintervals is not None)
        ):
            if at_floor and err > target:
                if np.all(tail <= floor) and terms is None:
                    # The coefficients are at the rounding floor, so `err` (about the
                    # error of the coarser comparison, often one from several
                    # refinements back) says little about this solution: measure
                    # the rounding level itself (:func:`_floor_error`).
                    err = _floor_error(disc, phi, coef, phis, q, m, t_end)
                else:
                    # Returned short of tol: two rounding-limited solutions can agree
                    # far better than either is right (a solution that passes through
                    # e^50 on the way to Φ ~ 1 keeps no digit). The tail estimate
                    # carries the rounding floor of the coefficients' size.
                    err = max(err, _tail_error(phi, phis, coef, t_end)[0])
            return Transition(phi=phi, work=work, error_estimate=err)
        stalled = stalling and corroborated
        previous = diff
        ratio = min(err / target, 1e300)  # err is inf when Φ has no digit yet
        if not corroborated:
            q_new = q + max(4, q // 4)  # refine once; this solution is the comparison
        elif slope < -0.05:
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


def _floor_error(
    disc: Discretization, phi: Array, coef: Array, phis: Array, q: int, m: int, t_end: float
) -> float:
    """Exponent error of a solution whose coefficients have reached the rounding floor.

    Once the last coefficients are rounding noise, more terms no longer change the
    truncation error, and the error of Φ is what rounding left in it. That is measured
    by one more solve, with q + Δ terms on the same subintervals (a different linear
    system, with its own rounding): δ = ‖Φ_q − Φ_{q+Δ}‖_F, mapped to the exponents by
    the first-order bound of :func:`exponent_error` (κ_i δ / |λ_i|: a worst-case
    direction of the measured size; the measured change of the exponents themselves,
    :func:`change_of`, counts too). δ is never taken below one rounding unit of the
    largest coefficient of each subinterval, eps·max|β|, relative to its Φ_j: no
    floating-point solution resolves Φ_j more finely, and a solution that passes
    through e^50 on the way to Φ ~ 1 keeps no digit however q is chosen (two such
    solutions can agree far better than either is right).

    Measured on the rotor of p = 1, ω_ζ = 1.2, μ = 0.9, γ = 15, C_T/σ = 0.05 (both
    formulations, q = 48…76): the estimate stayed 2.4–60 times above the actual error
    (reference dop853 and radau at rtol 1e-13, agreeing to 3e-13), while the tail
    estimate's worst-case floor of 32·q·eps was ~300 times above it and the comparison
    with the solution of several refinements before ~10⁵ times.
    """
    step = q - _comparison_terms(q)
    phi_fine = chain(_solve(disc, q + step, m)[0])
    if not np.all(np.isfinite(phi_fine)):
        return _tail_error(phi, phis, coef, t_end)[0]
    a = np.abs(coef)
    scale = np.minimum(1.0, [fro_norm(p) for p in phis])
    with np.errstate(divide="ignore"):
        rounding = float((_EPS * a.max(axis=(1, 2, 3)) / scale).sum()) * fro_norm(phi)
    delta = max(fro_norm(phi - phi_fine), rounding)
    return max(exponent_error(phi, delta, t_end), change_of(phi, phi_fine, t_end))


#: The tail test accepts a first solution only when its coefficients fall at least this
#: fast (log per term) over their last half: well inside the super-geometric regime of
#: an entire solution, where the first neglected coefficient is far below the last kept.
_TAIL_SLOPE = -0.5
#: Safety factor on the tail estimate (see :func:`_tail_estimate`).
_TAIL_SAFETY = 1.0
#: The decay credit of :func:`_tail_estimate` is never below this (no more than
#: ~2.3 decades per term of observed decay is believed).
_CREDIT_FLOOR = 0.01


def _accept_by_tail(
    phi: Array, phis: Array, coef: Array, t_end: float, target: float, q: int, m: int
) -> Transition | None:
    """Accept a first solution without a comparison solve when its tail is tiny.

    When the solution's Chebyshev coefficients decay fast (slope ≤ ``_TAIL_SLOPE``),
    the truncation error of Φ is estimated from its last coefficients
    (:func:`_tail_estimate`) and mapped to the exponents by :func:`exponent_error`.
    If that is below the target, the second (comparison) solve is skipped.
    Returns None when the test is inconclusive.
    """
    if not np.all(np.isfinite(phi)):
        return None
    dphi, slope = _tail_estimate(coef, phis)
    if slope > _TAIL_SLOPE:
        return None
    err, lam = _tail_exponent_error(phi, dphi, t_end)
    if err > target:
        return None
    return Transition(
        phi=phi, work={"terms": int(q), "subintervals": int(m)}, error_estimate=err, eigenvalues=lam
    )


def _tail_estimate(coef: Array, phis: Array) -> tuple[float, float]:
    """Relative ‖δΦ‖/‖Φ‖ of one solution from its last coefficients, and their decay slope.

    Per subinterval: the Frobenius norm of the summed magnitudes of the last two
    coefficients, times the decay observed over the last half of the expansion carried
    two terms further, 2·exp(2·slope) (capped at 1, floored at ``_CREDIT_FLOOR``), and
    never below the rounding floor; divided by min(1, ‖Φ_j‖_F) (the coefficients of a
    subinterval are on the scale of its start, Φ = I, and its relative error is what
    the product of the subintervals inherits); summed over the subintervals. The credit
    is what the first neglected coefficients are likely to be; measured on rotors
    (b = 1…5, μ = 0.1, 0.4), Mathieu and random trigonometric systems with q = 8…38,
    the actual exponent error stayed at least 3.7 times below the estimate without the
    factor 2 (typically 10–100 times).

    Parameters
    ----------
    coef : ndarray, shape (m, units, q, columns)
    phis : ndarray, shape (m, N, N)
        Φ over each subinterval.

    Returns
    -------
    dphi_rel : float
        The estimate of ‖δΦ‖_F / ‖Φ‖_F for the product of the subintervals.
    slope : float
        log|coefficient| per term over the last half (see :func:`_decay_slope`).
    """
    q = coef.shape[2]
    a = np.abs(coef)
    last = a[:, :, max(q - 2, 0) :, :].sum(axis=2)  # (m, units, cols)
    tail = np.sqrt(np.einsum("jac,jac->j", last, last))
    floor = (32.0 * _EPS * q) * a.max(axis=(1, 2, 3))
    slope = _decay_slope(a.max(axis=(0, 1, 3)))
    credit = min(1.0, max(_CREDIT_FLOOR, 2.0 * math.exp(2.0 * min(slope, 0.0))))
    scale = np.minimum(1.0, [fro_norm(p) for p in phis])
    with np.errstate(divide="ignore"):
        total = float((np.maximum(credit * tail, floor) / scale).sum())
    return _TAIL_SAFETY * total, slope


def _tail_exponent_error(
    phi: Array, dphi_rel: float, t_end: float
) -> tuple[float, NDArray[np.complex128]]:
    # Frobenius: a cheap upper bound of the 2-norm (scaled: no underflow for tiny Φ).
    return exponent_error_and_eigenvalues(phi, dphi_rel * fro_norm(phi), t_end)


def _tail_error(
    phi: Array, phis: Array, coef: Array, t_end: float
) -> tuple[float, NDArray[np.complex128]]:
    """Exponent error from the last coefficients (:func:`_tail_estimate`); eigenvalues."""
    return _tail_exponent_error(phi, _tail_estimate(coef, phis)[0], t_end)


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
