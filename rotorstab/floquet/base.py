"""The contract every Floquet method fulfils, and the result it returns."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from rotorstab.errors import ConvergenceError, FloquetInputError
from rotorstab.floquet.lapack import eigenvalues
from rotorstab.floquet.system import PeriodicSystem

__all__ = ["FloquetMethod", "FloquetResult", "Transition", "analyse"]


@dataclass(frozen=True)
class Transition:
    """What a method computes: the transition matrix over one stretch of time.

    Attributes
    ----------
    phi : ndarray, shape (N, N)
        Φ(t_end) with Φ(0) = I, state order (y, y') for second-order systems.
    work : dict
        Work counters: ``terms`` and ``subintervals`` for Chebyshev methods,
        ``nfev`` (and ``passes``) for integrators.
    error_estimate : float
        The method's own estimate of the absolute error in the real parts of the
        exponents; NaN when an integrator's rtol/atol were fixed by the caller.
    eigenvalues : ndarray of complex, shape (N,), optional
        Eigenvalues of ``phi`` when the method already computed them (for its error
        estimate); :func:`analyse` then does not decompose Φ again.
    exponents : ndarray of complex, shape (N,), optional
        The exponents s_j with ``eigenvalues = exp(s_j t_end)``, when the method knows
        them without the ambiguity of the logarithm (``hill``, ``averaged``): their
        imaginary parts become :attr:`FloquetResult.frequencies`.
    approximate : bool
        The method is an approximation of the periodic system, not a Floquet solver
        (``averaged``); its ``error_estimate`` is NaN.
    """

    phi: NDArray[np.float64]
    work: dict[str, int]
    error_estimate: float
    eigenvalues: NDArray[np.complex128] | None = None
    exponents: NDArray[np.complex128] | None = None
    approximate: bool = False


class FloquetMethod(ABC):
    """A way of computing the Floquet transition matrix of a periodic system.

    The contract, which :func:`rotorstab.floquet` relies on:

    1. ``name`` is the registry key; ``options`` maps every accepted option to its
       default. Unknown options are refused (with the valid names) before any work.
    2. :meth:`transition` is given a validated :class:`PeriodicSystem`, the end time
       ``t_end`` (the fundamental period, ``period / repeats``) and ``tol``, the target
       absolute error in the real parts of the characteristic exponents. It returns a
       :class:`Transition` with Φ(t_end), Φ(0) = I, in state order (y, y').
    3. A method meets ``tol`` by its own accuracy control, without the caller choosing
       its resolution; options may override that choice.
    4. A method that cannot handle the system (e.g. a singular mass matrix where it
       needs the inverse) raises :class:`~rotorstab.errors.FloquetInputError`; one
       that fails to converge raises :class:`~rotorstab.errors.ConvergenceError`.
    5. Methods keep no state between calls except caches that depend only on
       resolution (operational matrices, expansions of cos kt and sin kt).

    Everything else — eigen-analysis, exponents, raising to ``repeats``, the Liouville
    check — is done once, by :func:`analyse`, for every method alike.
    """

    name: ClassVar[str]
    options: ClassVar[dict[str, Any]] = {}
    #: What each option accepts, in words (for error messages naming a case-file key).
    option_allowed: ClassVar[dict[str, str]] = {}

    def __init__(self, **options: Any) -> None:
        unknown = sorted(set(options) - set(self.options))
        if unknown:
            valid = ", ".join(sorted(self.options)) or "none"
            raise FloquetInputError(
                f"method {self.name!r} has no option {', '.join(map(repr, unknown))}; "
                f"valid options: {valid}"
            )
        self.config = {**self.options, **options}

    @abstractmethod
    def transition(self, system: PeriodicSystem, t_end: float, tol: float) -> Transition:
        """Φ(t_end) of ``system`` to the accuracy ``tol`` (see the class contract)."""


@dataclass(frozen=True)
class FloquetResult:
    r"""Floquet analysis of a periodic system over one period T.

    Attributes
    ----------
    ftm : ndarray, shape (N, N)
        Floquet transition matrix Φ(T), Φ(0) = I, state order (y, y').
    multipliers : ndarray of complex, shape (N,)
        Eigenvalues λ_j of Φ(T), sorted by decreasing modulus.
    exponents : ndarray of complex, shape (N,)
        Characteristic exponents :math:`s_j = \ln(\lambda_j) / T` on the principal
        branch of the logarithm: real part :math:`\ln|\lambda_j| / T` (unique),
        imaginary part :math:`\arg(\lambda_j)/T \in (-\pi/T, \pi/T]` (defined only
        modulo :math:`2\pi/T`). For T = 2π and time in radians of azimuth, the units
        are per rev and the imaginary parts lie in (-1/2, 1/2].
    max_real_exponent : float
        :math:`\max_j \mathrm{Re}\, s_j`; the system is stable when it is negative.
    critical_frequency : float
        Imaginary part of the exponent with the largest real part.
    method : str
        Name of the method used.
    tol : float
        Requested accuracy of the real parts of the exponents.
    work : dict
        The method's work counters (terms, subintervals, nfev ...).
    error_estimate : float
        The method's estimate of the error in the real parts of the exponents.
    liouville : float
        :math:`|\det\Phi / \exp(\int_0^T \mathrm{tr}A\,dt) - 1|`, a check that costs
        nothing and catches a wrong Φ. It is only as good as det Φ can be in double
        precision: when multipliers span many decades (a heavily damped mode beside an
        undamped one) det Φ is their product and rounding alone makes this large, or
        ``inf``, for a correct Φ — the sweeps allow for that
        (:func:`rotorstab.sweep.point.liouville_limit`).
    period : float
        T.
    system : PeriodicSystem or None
        The system analysed (for :attr:`modes`; not compared, not shown).
    frequencies : ndarray of float, shape (N,), or None
        Imaginary parts of the exponents, in the order of ``exponents``, without the
        ambiguity modulo 2π/T, when the method determines them (``hill``: the copy
        whose harmonic content is centred on the zero harmonic; ``averaged``: the
        eigenvalues of the constant system); None for the others.
    approximate : bool
        True when the result is that of an approximation of the periodic system
        (``averaged``), not a Floquet analysis of it.
    """

    ftm: NDArray[np.float64]
    multipliers: NDArray[np.complex128]
    exponents: NDArray[np.complex128]
    max_real_exponent: float
    critical_frequency: float
    method: str
    tol: float
    work: dict[str, int] = field(default_factory=dict)
    error_estimate: float = math.nan
    liouville: float = math.nan
    period: float = 2.0 * math.pi
    frequencies: NDArray[np.float64] | None = None
    approximate: bool = False
    system: PeriodicSystem | None = field(default=None, compare=False, repr=False)

    @property
    def stable(self) -> bool:
        """True when every exponent has a negative real part."""
        return self.max_real_exponent < 0.0

    @property
    def modes(self) -> Any:
        """The Floquet modes (:func:`rotorstab.floquet.modes.floquet_modes`), P = 1.

        Resolved frequencies, damping ratios, energy fractions and shapes of every
        exponent, in their order; computed on first use (about a millisecond).
        """
        cached = self.__dict__.get("_modes")
        if cached is None:
            if self.system is None:
                raise ValueError("this result carries no system; use floquet_modes(system, result)")
            from rotorstab.floquet.modes import floquet_modes

            cached = floquet_modes(self.system, self)
            object.__setattr__(self, "_modes", cached)
        return cached


def analyse(
    system: PeriodicSystem, transition: Transition, method: str, tol: float
) -> FloquetResult:
    """Turn Φ over the fundamental period into the full Floquet result.

    Parameters
    ----------
    system : PeriodicSystem
        The system whose period and repeats apply.
    transition : Transition
        Φ over ``system.period / system.repeats``.
    method : str
        Name recorded in the result.
    tol : float
        Requested tolerance, recorded.
    """
    phi_sub = np.asarray(transition.phi, dtype=float)
    N = system.state_dim
    if phi_sub.shape != (N, N):
        raise FloquetInputError(f"method returned Φ of shape {phi_sub.shape}, expected {(N, N)}")
    norm = float(np.abs(phi_sub).max())
    if not _REPRESENTABLE[0] < norm < _REPRESENTABLE[1]:
        # Below ~1e-290 Φ is denormal or zero (above, about to overflow): its eigenvalues,
        # and so the exponents, carry no digits; every estimate built on Φ would be void.
        raise ConvergenceError(
            f"Φ over the period has entries up to {norm:.3g}, beyond what double precision holds "
            f"(1e-290 … 1e290): the solution {'decays' if norm < 1 else 'grows'} by more "
            "than ~660 e-folds over one period, and its exponents cannot be computed "
            "from Φ"
        )
    T = system.period
    m = system.repeats
    t_sub = T / m
    sub_multipliers = np.asarray(
        eigenvalues(phi_sub) if transition.eigenvalues is None else transition.eigenvalues,
        dtype=complex,
    )
    ftm = np.linalg.matrix_power(phi_sub, m) if m > 1 else phi_sub
    # Eigenvalues of the sub-period map raised to m are more accurate than those of
    # its m-th power; the real parts of the exponents come from them directly.
    multipliers = sub_multipliers**m
    with np.errstate(divide="ignore"):
        real = np.log(np.abs(sub_multipliers)) / t_sub
    imag = np.angle(multipliers) / T
    # arg λ is in (-π, π]; a negative real λ with a rounding-level negative imaginary
    # part would give -π: taken as +π, the documented end of the branch.
    imag[imag <= -(1.0 - 1e-12) * math.pi / T] = math.pi / T
    # By decreasing real part; within a conjugate pair (equal real parts) the exponent
    # with the positive imaginary part first, so critical_frequency is ≥ 0 for a pair.
    order = np.lexsort((-imag, -real))
    multipliers = multipliers[order]
    exponents = real[order] + 1j * imag[order]
    frequencies = None
    if transition.exponents is not None:
        frequencies = np.asarray(transition.exponents, dtype=complex).imag[order]
    sign, logdet = np.linalg.slogdet(phi_sub)
    liouville = _liouville(float(sign), float(logdet), system.trace_integral() / m)
    return FloquetResult(
        ftm=ftm,
        multipliers=multipliers,
        exponents=exponents,
        max_real_exponent=float(exponents.real[0]),
        critical_frequency=float(exponents.imag[0]),
        method=method,
        tol=tol,
        work=dict(transition.work),
        error_estimate=float(transition.error_estimate),
        liouville=liouville,
        period=T,
        system=system,
        frequencies=frequencies,
        approximate=bool(transition.approximate),
    )


#: Sizes (largest |entry|) of Φ whose eigenvalues double precision can still resolve
#: (e^±668).
_REPRESENTABLE = (1e-290, 1e290)


def _liouville(sign: float, logdet: float, expected: float) -> float:
    """|det Φ / exp(∫ tr A) − 1| from slogdet's (sign, log|det Φ|), without overflow.

    ``inf`` when det Φ is zero, of the wrong sign, or off by more than e^700 (the
    determinant of a strongly decaying system can underflow to an exact zero).
    """
    gap = logdet - expected
    if sign == 0 or not math.isfinite(gap):
        return math.inf
    if sign < 0:
        return 1.0 + math.exp(gap) if gap < 700.0 else math.inf
    return abs(math.expm1(gap)) if gap < 700.0 else math.inf
