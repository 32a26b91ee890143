"""The periodic linear system that every Floquet method consumes."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rotorstab.errors import FloquetInputError
from rotorstab.floquet.fourier import FourierSeries

__all__ = ["MatrixFunction", "PeriodicSystem", "require_invertible"]

#: A coefficient: a constant (n, n) array, a callable t -> (n, n) array, or a FourierSeries.
MatrixFunction = ArrayLike | Callable[[float], ArrayLike] | FourierSeries

_T = TypeVar("_T")

_Role = Literal["mass", "damping", "stiffness", "A"]


class _Coefficient:
    """One matrix coefficient, evaluated at one t or many t."""

    def __init__(self, value: MatrixFunction, role: str, period: float, vectorized: bool) -> None:
        self.role = role
        self.series: FourierSeries | None = None
        self.const: NDArray[np.float64] | None = None
        self.func: Callable[[float], ArrayLike] | None = None
        self.vectorized = vectorized
        if isinstance(value, FourierSeries):
            if not math.isclose(value.period, period, rel_tol=1e-12):
                raise FloquetInputError(
                    f"{role}: Fourier series period {value.period} differs from the "
                    f"system period {period}"
                )
            if value.is_constant:
                self.const = value.mean()
            else:
                self.series = value
        elif callable(value):
            self.func = value
        else:
            arr = np.array(value, dtype=float)
            self.const = arr
        probe = self(0.0)
        if probe.ndim != 2 or probe.shape[0] != probe.shape[1]:
            raise FloquetInputError(
                f"{role} must be a square (n, n) matrix; got shape {probe.shape}"
            )
        self.n = probe.shape[0]
        # A callable is checked for finiteness where the methods will sample it.
        sample = self(np.linspace(0.0, period, 7))
        if not np.all(np.isfinite(sample)):
            raise FloquetInputError(f"{role} has non-finite entries")
        if self.const is not None:
            self.const.setflags(write=False)

    @property
    def is_constant(self) -> bool:
        return self.const is not None

    def __call__(self, t: ArrayLike) -> NDArray[np.float64]:
        t_arr = np.asarray(t, dtype=float)
        if self.const is not None:
            if t_arr.ndim == 0:
                return self.const
            return np.broadcast_to(self.const, (*t_arr.shape, *self.const.shape))
        if self.series is not None:
            return self.series(t_arr)
        assert self.func is not None
        if t_arr.ndim == 0:
            return np.asarray(self.func(float(t_arr)), dtype=float)
        if self.vectorized:
            return np.asarray(self.func(t_arr), dtype=float)
        return np.stack([np.asarray(self.func(float(s)), dtype=float) for s in t_arr.ravel()])


@dataclass(frozen=True, eq=False)
class PeriodicSystem:
    r"""A linear system with T-periodic coefficients.

    Either second order, :math:`M(t)\,y'' + C(t)\,y' + K(t)\,y = 0` with n degrees of
    freedom, or first order, :math:`x' = A(t)\,x`. The state of a second-order system
    is ordered :math:`x = (y, y')`, so its state matrix is
    :math:`A = [[0, I], [-M^{-1}K, -M^{-1}C]]`.

    Build one with :meth:`from_second_order`, :meth:`from_first_order` or
    :meth:`from_fourier`; do not call the constructor directly.

    Attributes
    ----------
    period : float
        T, the period of the coefficients.
    order : {1, 2}
        Order of the equations.
    n : int
        Degrees of freedom (order 2) or states (order 1).
    repeats : int
        The coefficients repeat this many times per period (T / repeats is their
        fundamental period). Floquet methods integrate over T / repeats and raise the
        result to this power.
    """

    period: float
    order: Literal[1, 2]
    n: int
    repeats: int
    _coefficients: dict[str, _Coefficient]

    # ---------------------------------------------------------- construction
    @classmethod
    def from_second_order(
        cls,
        mass: MatrixFunction,
        damping: MatrixFunction,
        stiffness: MatrixFunction,
        period: float,
        *,
        vectorized: bool = False,
        repeats: int | None = None,
    ) -> PeriodicSystem:
        """A second-order system M(t) y'' + C(t) y' + K(t) y = 0.

        Parameters
        ----------
        mass, damping, stiffness : array_like (n, n), callable or FourierSeries
            Each a constant matrix, a function t ↦ (n, n) array, or a
            :class:`FourierSeries` of the same period.
        period : float
            T > 0.
        vectorized : bool
            The callables accept an array of times, shape (s,), and return (s, n, n).
        repeats : int, optional
            Number of identical sub-periods; by default detected from Fourier series
            (1 for callables).
        """
        period = _check_period(period)
        coeffs = {
            "mass": _Coefficient(mass, "mass", period, vectorized),
            "damping": _Coefficient(damping, "damping", period, vectorized),
            "stiffness": _Coefficient(stiffness, "stiffness", period, vectorized),
        }
        sizes = {role: c.n for role, c in coeffs.items()}
        if len(set(sizes.values())) != 1:
            raise FloquetInputError(f"mass, damping and stiffness must have one size; got {sizes}")
        n = coeffs["mass"].n
        return cls(period, 2, n, _repeats(coeffs, repeats), coeffs)

    @classmethod
    def from_first_order(
        cls,
        A: MatrixFunction,
        period: float,
        *,
        vectorized: bool = False,
        repeats: int | None = None,
    ) -> PeriodicSystem:
        """A first-order system x' = A(t) x.

        Parameters
        ----------
        A : array_like (n, n), callable or FourierSeries
            The state matrix.
        period : float
            T > 0.
        vectorized : bool
            The callable accepts an array of times and returns (s, n, n).
        repeats : int, optional
            Number of identical sub-periods (detected for Fourier series).
        """
        period = _check_period(period)
        coeffs = {"A": _Coefficient(A, "A", period, vectorized)}
        return cls(period, 1, coeffs["A"].n, _repeats(coeffs, repeats), coeffs)

    @classmethod
    def from_fourier(
        cls,
        period: float,
        *,
        A: FourierSeries | None = None,
        mass: FourierSeries | ArrayLike | None = None,
        damping: FourierSeries | None = None,
        stiffness: FourierSeries | None = None,
    ) -> PeriodicSystem:
        """A system whose coefficients are finite Fourier series.

        Give ``A`` for a first-order system, or ``damping`` and ``stiffness`` (and
        optionally ``mass``, default the identity) for a second-order one. The
        Chebyshev methods expand such coefficients exactly.
        """
        if A is not None:
            if damping is not None or stiffness is not None or mass is not None:
                raise FloquetInputError("give either A or mass/damping/stiffness, not both")
            return cls.from_first_order(A, period)
        if damping is None or stiffness is None:
            raise FloquetInputError("a second-order Fourier system needs damping and stiffness")
        if mass is None:
            mass = np.eye(stiffness.shape[0])
        return cls.from_second_order(mass, damping, stiffness, period)

    def __getstate__(self) -> dict[str, object]:
        # Preparations are a cache (some hold closures): never pickled or copied.
        state = dict(self.__dict__)
        state.pop("_prepared", None)
        return state

    # -------------------------------------------------------------- queries
    def prepared(self, key: object, build: Callable[[], _T]) -> _T:
        """A value derived from this system's coefficients, built once and kept.

        The system is immutable, so what a method prepares from it (expansions,
        amplitude tables, the trace integral) is reused by every later call on the
        same system: a tighter tolerance, another method, the steps of a search.
        Nothing computed from a result is kept, only preparations. A failed build
        (an exception) is not kept.

        Parameters
        ----------
        key : hashable
            What is prepared (methods use their name, plus e.g. the interval).
        build : callable
            Makes the value.
        """
        memo: dict[object, object] | None = self.__dict__.get("_prepared")
        if memo is None:
            memo = {}
            object.__setattr__(self, "_prepared", memo)
        if key not in memo:
            memo[key] = build()
        return memo[key]  # type: ignore[return-value]

    @property
    def state_dim(self) -> int:
        """Dimension of the first-order state (2n for second order)."""
        return 2 * self.n if self.order == 2 else self.n

    def coefficient(self, role: _Role) -> _Coefficient:
        """The named coefficient ("mass", "damping", "stiffness" or "A")."""
        try:
            return self._coefficients[role]
        except KeyError:
            raise FloquetInputError(
                f"a system of order {self.order} has no {role!r} coefficient"
            ) from None

    def fourier(self, role: _Role) -> FourierSeries | None:
        """The coefficient as a Fourier series, or None when it is a callable."""
        c = self.coefficient(role)
        if c.const is not None:
            return FourierSeries.constant(c.const, self.period)
        return c.series

    @property
    def is_fourier(self) -> bool:
        """All coefficients are constants or Fourier series."""
        return all(c.func is None for c in self._coefficients.values())

    @property
    def is_constant(self) -> bool:
        """All coefficients are constant."""
        return all(c.is_constant for c in self._coefficients.values())

    def mass(self, t: ArrayLike) -> NDArray[np.float64]:
        """M(t), shape (n, n) or (s, n, n) for s times."""
        return self.coefficient("mass")(t)

    def damping(self, t: ArrayLike) -> NDArray[np.float64]:
        """C(t), shape (n, n) or (s, n, n)."""
        return self.coefficient("damping")(t)

    def stiffness(self, t: ArrayLike) -> NDArray[np.float64]:
        """K(t), shape (n, n) or (s, n, n)."""
        return self.coefficient("stiffness")(t)

    def state_matrix(self, t: ArrayLike) -> NDArray[np.float64]:
        """A(t) of x' = A x, shape (N, N) or (s, N, N) with N = state_dim.

        Raises
        ------
        FloquetInputError
            If the mass matrix is singular at one of the times.
        """
        if self.order == 1:
            return self.coefficient("A")(t)
        t_arr = np.asarray(t, dtype=float)
        ts = np.atleast_1d(t_arr)
        n = self.n
        m = self.mass(ts)
        rhs = np.concatenate([self.stiffness(ts), self.damping(ts)], axis=-1)
        require_invertible(m)
        minv_kc = np.linalg.solve(m, rhs)
        a = np.zeros((ts.size, 2 * n, 2 * n))
        a[:, :n, n:] = np.eye(n)
        a[:, n:, :] = -minv_kc
        return a[0] if t_arr.ndim == 0 else a

    def state_fourier(self) -> FourierSeries | None:
        """A(t) as a Fourier series, when the coefficients are series and M is constant.

        Returns None otherwise (a periodic mass matrix makes A(t) a ratio of series).
        """
        if not self.is_fourier:
            return None
        if self.order == 1:
            return self.fourier("A")
        if not self.coefficient("mass").is_constant:
            return None
        n = self.n
        mass = np.asarray(self.coefficient("mass").const)
        require_invertible(mass)
        minv = np.linalg.inv(mass)
        damp = self.fourier("damping")
        stiff = self.fourier("stiffness")
        assert damp is not None and stiff is not None
        h = max(damp.num_harmonics, stiff.num_harmonics)
        damp, stiff = damp.padded(h), stiff.padded(h)
        cos = np.zeros((h + 1, 2 * n, 2 * n))
        sin = np.zeros_like(cos)
        cos[0, :n, n:] = np.eye(n)
        cos[:, n:, :n] = -minv @ stiff.cos
        cos[:, n:, n:] = -minv @ damp.cos
        sin[:, n:, :n] = -minv @ stiff.sin
        sin[:, n:, n:] = -minv @ damp.sin
        return FourierSeries(cos=cos, sin=sin, period=self.period)

    def trace_integral(self) -> float:
        """∫₀ᵀ tr A(t) dt, for Liouville's identity det Φ(T) = exp(∫ tr A).

        Exact for Fourier systems with a constant mass matrix; otherwise
        Gauss-Legendre quadrature refined until it stops changing (to 1e-14).
        Computed once per system.
        """
        return self.prepared("trace-integral", self._trace_integral)

    def _trace_integral(self) -> float:
        T = self.period
        if self.order == 1 and self.coefficient("A").series is not None:
            return float(T * np.trace(self.coefficient("A").series.mean()))
        if self.order == 2 and self.coefficient("mass").is_constant:
            damp = self.coefficient("damping")
            mean_c = damp.const if damp.const is not None else None
            if mean_c is None and damp.series is not None:
                mean_c = damp.series.mean()
            if mean_c is not None:
                minv = np.linalg.inv(self.coefficient("mass").const)
                return float(-T * np.trace(minv @ mean_c))
        previous = None
        for num in (16, 32, 64, 128, 256, 512):
            x, w = np.polynomial.legendre.leggauss(num)
            t = 0.5 * T * (x + 1.0)
            traces = np.trace(self.state_matrix(t), axis1=1, axis2=2)
            value = float(0.5 * T * w @ traces)
            if previous is not None and abs(value - previous) <= 1e-14 * max(1.0, abs(value)):
                return value
            previous = value
        return value


#: Mass matrices with a larger condition number count as singular.
SINGULAR_CONDITION = 1e14


def require_invertible(mass: ArrayLike) -> None:
    """Raise FloquetInputError if a mass matrix (or a stack of them) is singular.

    Parameters
    ----------
    mass : array_like, shape (n, n) or (s, n, n)
        M, or M at s times.
    """
    cond = np.linalg.cond(np.asarray(mass, dtype=float))
    if not np.all(np.isfinite(cond)) or np.any(cond > SINGULAR_CONDITION):
        raise FloquetInputError(
            f"the mass matrix is singular (condition number {np.max(cond):.3g}); this "
            "method needs M invertible (cheb-direct does not)"
        )


def _check_period(period: float) -> float:
    try:
        value = float(period)
    except (TypeError, ValueError):
        raise FloquetInputError(f"period must be a number, got {period!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise FloquetInputError(f"period must be finite and > 0, got {period!r}")
    return value


def _repeats(coeffs: dict[str, _Coefficient], requested: int | None) -> int:
    if requested is not None:
        if int(requested) != requested or requested < 1:
            raise FloquetInputError(f"repeats must be a positive integer, got {requested!r}")
        return int(requested)
    if any(c.func is not None for c in coeffs.values()):
        return 1
    result = 0
    for c in coeffs.values():
        if c.series is not None:
            result = math.gcd(result, c.series.repeats())
    return result or 1
