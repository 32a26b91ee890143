"""The periodic linear system that every Floquet method consumes."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rotorstab.errors import FloquetInputError, RotorstabError
from rotorstab.floquet.fourier import FourierSeries, check_period, real_array

__all__ = ["MatrixFunction", "PeriodicSystem", "require_invertible"]

#: A coefficient: a constant (n, n) array, a callable t -> (n, n) array, or a FourierSeries.
MatrixFunction = ArrayLike | Callable[[float], ArrayLike] | FourierSeries

_T = TypeVar("_T")

_Role = Literal["mass", "damping", "stiffness", "A"]


class _Coefficient:
    """One matrix coefficient, evaluated at one t or many t.

    A callable's values are checked at every evaluation (real, finite, the shape of
    the first one): a method may sample it anywhere in the period, and a bad value
    found there must surface as this role's FloquetInputError, not as a raw numpy
    exception, a NaN or a silently dropped imaginary part deep inside the method.
    """

    def __init__(self, value: MatrixFunction, role: str, period: float, vectorized: bool) -> None:
        self.role = role
        self.series: FourierSeries | None = None
        self.const: NDArray[np.float64] | None = None
        self.func: Callable[[float], ArrayLike] | None = None
        self.vectorized = vectorized
        self.n = 0  # set below; the shape checks of the first evaluation read it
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
            shape: tuple[int, ...] = value.shape
        elif callable(value):
            self.func = value
            shape = self._evaluate(0.0, None).shape
        else:
            # A copy: the caller's array stays writable, ours is frozen below.
            self.const = np.array(real_array(value, role, "(n, n)"))
            shape = self.const.shape
        if len(shape) != 2 or shape[0] != shape[1] or shape[0] < 1:
            raise FloquetInputError(
                f"{role} must be a square (n, n) matrix with n ≥ 1; got shape {shape}"
            )
        self.n = shape[0]
        if self.const is not None:
            if not np.all(np.isfinite(self.const)):
                raise FloquetInputError(f"{role} has non-finite entries")
            self.const.setflags(write=False)
        elif self.func is not None:
            # Through the path the methods use: a vectorized callable must return
            # (s, n, n) for s times, and its values are checked where sampled.
            self(np.linspace(0.0, period, 7))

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
        square = (self.n, self.n)
        if t_arr.ndim == 0:
            return self._evaluate(float(t_arr), square)
        if t_arr.size == 0:
            return np.zeros((*t_arr.shape, *square))
        if self.vectorized:
            ts = t_arr.ravel()
            return self._evaluate(ts, (ts.size, *square)).reshape(*t_arr.shape, *square)
        values = [self._evaluate(float(s), square) for s in t_arr.ravel()]
        return np.stack(values).reshape(*t_arr.shape, *square)

    def _evaluate(
        self, t: float | NDArray[np.float64], shape: tuple[int, ...] | None
    ) -> NDArray[np.float64]:
        """The callable at t, checked: real, finite and of ``shape`` (when given)."""
        assert self.func is not None
        if isinstance(t, float):
            at = f"t = {t:.6g}"
            expected = "(n, n)" if shape is None else f"{shape}"
        else:
            at = f"{t.size} times t = {t.min():.6g} … {t.max():.6g}"
            expected = f"{shape} (vectorized=True: one (n, n) matrix per time)"
        try:
            raw = self.func(t)
        except RotorstabError:
            raise  # already one of ours, with its own message
        except Exception as err:
            raise FloquetInputError(
                f"{self.role}: the coefficient function raised {type(err).__name__} at "
                f"{at} (it must return a real array of shape {expected}): {err}"
            ) from err
        value = real_array(raw, f"{self.role} at {at}", expected)
        if shape is not None and value.shape != shape:
            raise FloquetInputError(
                f"{self.role} must return a real array of shape {expected} at {at}; "
                f"got shape {value.shape}"
            )
        if not np.all(np.isfinite(value)):
            if not isinstance(t, float):
                bad = ~np.isfinite(value).reshape(value.shape[0], -1).all(axis=1)
                at = f"t = {t[np.argmax(bad)]:.6g}"
            raise FloquetInputError(f"{self.role} returned non-finite values at {at}")
        return value

    def check_repeats(self, repeats: int, period: float) -> None:
        """Raise FloquetInputError unless this coefficient has period T / repeats.

        Exact for a Fourier series (only harmonics that are multiples of ``repeats``
        may be present); a callable is sampled, so a mismatch between the samples can
        go unseen.
        """
        if repeats == 1 or self.const is not None:
            return
        sub = period / repeats
        if self.series is not None:
            present = [int(k) for k in self.series.active_harmonics(REPEATS_RTOL) if k > 0]
            wrong = [k for k in present if k % repeats]
            if wrong:
                raise FloquetInputError(
                    f"{self.role}: the coefficients do not repeat {repeats} times per "
                    f"period: harmonic {wrong[0]} is present, and only multiples of "
                    f"{repeats} may be; repeats must divide {math.gcd(*present)}, or be "
                    "left out to be detected"
                )
            return
        # Irregular offsets, so that a symmetry of the coefficient about t = 0 or about
        # the middle of a sub-period cannot hide a mismatch; each point is compared with
        # the next sub-period and with one further away, so a wrong repeats far above
        # the true one (a tiny sub-period) is still caught.
        j = np.arange(REPEATS_SAMPLES)
        t = sub * ((0.1234 + 0.6180339887 * j) % 1.0)
        far = 1 + (j * (repeats - 1)) // REPEATS_SAMPLES
        base = self(t)
        for shift in (np.ones_like(far), far):
            other = self(t + shift * sub)
            scale = max(np.max(np.abs(base)), np.max(np.abs(other)))
            gap = np.abs(other - base).reshape(t.size, -1).max(axis=1)
            worst = int(np.argmax(gap))
            if gap[worst] > REPEATS_RTOL_SAMPLED * scale:
                raise FloquetInputError(
                    f"{self.role}: the coefficients do not repeat {repeats} times per "
                    f"period: {self.role}(t) and {self.role}(t + {int(shift[worst])}·T/"
                    f"{repeats}) differ by {gap[worst]:.3g} at t = {t[worst]:.6g}; give "
                    "repeats only when the coefficients have period T / repeats, or "
                    "leave it out (1)"
                )


#: Harmonics below this fraction of a series' largest coefficient count as absent
#: when a given ``repeats`` is checked.
REPEATS_RTOL = 1e-12
#: Relative difference (to the largest sampled entry) a callable may show between
#: t and t + T / repeats; and the number of t sampled.
REPEATS_RTOL_SAMPLED = 1e-9
REPEATS_SAMPLES = 8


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
            :class:`FourierSeries` of the same period; n ≥ 1. Entries must be real
            and finite: a complex array is accepted only when every imaginary part
            is exactly zero. A function's values are checked wherever a method
            evaluates it.
        period : float
            T > 0, a Python or numpy int or float (not a string or a bool).
        vectorized : bool
            The callables accept an array of times, shape (s,), and return (s, n, n).
        repeats : int, optional
            Number of identical sub-periods; by default detected from Fourier series
            (1 for callables). A given value is checked: exactly for Fourier series
            (only harmonics that are multiples of it may be present), by sampling
            for callables (t against t + T / repeats, at 8 points).

        Raises
        ------
        FloquetInputError
            For any malformed input, naming the role (mass, damping, stiffness,
            period, repeats, vectorized) and what it allows.
        """
        period = check_period(period)
        _check_flag(vectorized, "vectorized")
        coeffs = {
            "mass": _Coefficient(mass, "mass", period, vectorized),
            "damping": _Coefficient(damping, "damping", period, vectorized),
            "stiffness": _Coefficient(stiffness, "stiffness", period, vectorized),
        }
        return cls._second_order(coeffs, period, repeats)

    @classmethod
    def _second_order(
        cls, coeffs: dict[str, _Coefficient], period: float, repeats: int | None
    ) -> PeriodicSystem:
        sizes = {role: c.n for role, c in coeffs.items()}
        if len(set(sizes.values())) != 1:
            raise FloquetInputError(f"mass, damping and stiffness must have one size; got {sizes}")
        n = coeffs["mass"].n
        return cls(period, 2, n, _repeats(coeffs, repeats, period), coeffs)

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
            The state matrix, n ≥ 1; real and finite, as for
            :meth:`from_second_order`.
        period : float
            T > 0, a Python or numpy int or float (not a string or a bool).
        vectorized : bool
            The callable accepts an array of times and returns (s, n, n).
        repeats : int, optional
            Number of identical sub-periods (detected for Fourier series); a given
            value is checked as in :meth:`from_second_order`.

        Raises
        ------
        FloquetInputError
            For any malformed input, naming the role (A, period, repeats,
            vectorized) and what it allows.
        """
        period = check_period(period)
        _check_flag(vectorized, "vectorized")
        coeffs = {"A": _Coefficient(A, "A", period, vectorized)}
        return cls(period, 1, coeffs["A"].n, _repeats(coeffs, repeats, period), coeffs)

    @classmethod
    def from_fourier(
        cls,
        period: float,
        *,
        A: FourierSeries | ArrayLike | None = None,
        mass: FourierSeries | ArrayLike | None = None,
        damping: FourierSeries | ArrayLike | None = None,
        stiffness: FourierSeries | ArrayLike | None = None,
    ) -> PeriodicSystem:
        """A system whose coefficients are finite Fourier series.

        Give ``A`` for a first-order system, or ``damping`` and ``stiffness`` (and
        optionally ``mass``, default the identity) for a second-order one. The
        Chebyshev methods expand such coefficients exactly. ``repeats`` is detected
        from the harmonics present.

        Parameters
        ----------
        period : float
            T > 0, the period of every series.
        A, mass, damping, stiffness : FourierSeries or array_like (n, n)
            Each a series of period T or a constant matrix (the series with only a
            mean, as everywhere else a coefficient is given). A callable is refused:
            it is no finite series (use :meth:`from_first_order` or
            :meth:`from_second_order`).

        Raises
        ------
        FloquetInputError
            For a callable, a missing or surplus coefficient, or any input that
            :meth:`from_second_order` refuses.
        """
        given = {"A": A, "mass": mass, "damping": damping, "stiffness": stiffness}
        for role, value in given.items():
            if callable(value) and not isinstance(value, FourierSeries):
                raise FloquetInputError(
                    f"from_fourier: {role} must be a FourierSeries or a constant (n, n) "
                    "matrix, not a function of t; use from_first_order or "
                    "from_second_order for one"
                )
        if A is not None:
            if damping is not None or stiffness is not None or mass is not None:
                raise FloquetInputError("give either A or mass/damping/stiffness, not both")
            return cls.from_first_order(A, period)
        if damping is None or stiffness is None:
            raise FloquetInputError("a second-order Fourier system needs damping and stiffness")
        period = check_period(period)
        coeffs = {
            "damping": _Coefficient(damping, "damping", period, False),
            "stiffness": _Coefficient(stiffness, "stiffness", period, False),
        }
        if mass is None:
            mass = np.eye(coeffs["stiffness"].n)
        coeffs = {"mass": _Coefficient(mass, "mass", period, False), **coeffs}
        return cls._second_order(coeffs, period, None)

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
            # A callable's non-finite value raises where it is sampled; this catches
            # what remains, an overflow of M⁻¹K or M⁻¹C from finite coefficients.
            traces = np.trace(self.state_matrix(t), axis1=1, axis2=2)
            if not np.all(np.isfinite(traces)):
                bad = t[np.argmin(np.isfinite(traces))]
                raise FloquetInputError(
                    f"the state matrix A(t) = [[0, I], [-M⁻¹K, -M⁻¹C]] has non-finite "
                    f"values at t = {bad:.6g}: the coefficients are too large for double "
                    "precision"
                )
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
    stack = np.asarray(mass, dtype=float)
    stack = stack.reshape(-1, *stack.shape[-2:])
    with np.errstate(divide="ignore", invalid="ignore"):
        cond = np.linalg.cond(stack)
        # Conditioned against M's largest size over the samples, not its own: M(t) =
        # cos²t is perfectly conditioned at t = π/2 as a 1 × 1 matrix of 4e-33, and
        # singular for the equations all the same.
        size = np.abs(stack).sum(axis=-2).max(axis=-1)
        cond = cond * (size.max() / size)
    if not np.all(np.isfinite(cond)) or np.any(cond > SINGULAR_CONDITION):
        raise FloquetInputError(
            f"the mass matrix is singular (condition number {np.max(cond):.3g}); this "
            "method needs M invertible (cheb-direct does not)"
        )


def _check_flag(value: object, name: str) -> None:
    # A truthy string such as "no" would otherwise switch the option on.
    if not isinstance(value, (bool, np.bool_)):
        raise FloquetInputError(f"{name} must be True or False, got {value!r}")


def _check_repeats(requested: object) -> int:
    # bool is an int in Python, but repeats=True is a slip, not "1"; an integral float
    # (3.0, as a YAML file may give it) is accepted like an int.
    value = None
    if isinstance(requested, (bool, np.bool_)):
        value = None
    elif isinstance(requested, (int, np.integer)):
        value = int(requested)
    elif isinstance(requested, (float, np.floating)) and float(requested).is_integer():
        value = int(requested)
    if value is None or value < 1:
        raise FloquetInputError(f"repeats must be a positive integer (1, 2, …), got {requested!r}")
    return value


def _repeats(coeffs: dict[str, _Coefficient], requested: object, period: float) -> int:
    if requested is not None:
        value = _check_repeats(requested)
        # A wrong value would integrate over a fraction of the period that does not
        # determine the rest, and give a wrong answer without any sign of it.
        for c in coeffs.values():
            c.check_repeats(value, period)
        return value
    if any(c.func is not None for c in coeffs.values()):
        return 1
    result = 0
    for c in coeffs.values():
        if c.series is not None:
            result = math.gcd(result, c.series.repeats())
    return result or 1
