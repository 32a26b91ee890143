"""Finite real Fourier series of matrix-valued periodic functions."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import reduce

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rotorstab.errors import FloquetInputError

__all__ = ["FourierSeries"]


@dataclass(frozen=True, eq=False)
class FourierSeries:
    r"""A matrix trigonometric polynomial of one period.

    .. math:: X(t) = \sum_{k=0}^{H} a_k \cos(k\omega t) + b_k \sin(k\omega t),
              \qquad \omega = 2\pi / T

    Parameters
    ----------
    cos : ndarray, shape (H + 1, n, m)
        Cosine coefficients :math:`a_k`; ``cos[0]`` is the mean.
    sin : ndarray, shape (H + 1, n, m)
        Sine coefficients :math:`b_k`; ``sin[0]`` must be zero.
    period : float
        The period T (same unit as t).
    """

    cos: NDArray[np.float64]
    sin: NDArray[np.float64]
    period: float

    def __post_init__(self) -> None:
        period = check_period(self.period, "Fourier series period")
        cos = real_array(self.cos, "Fourier cos coefficients", "(H+1, n, m)")
        sin = real_array(self.sin, "Fourier sin coefficients", "(H+1, n, m)")
        if cos.ndim != 3 or cos.shape != sin.shape:
            raise FloquetInputError(
                f"Fourier coefficients must both have shape (H+1, n, m); got {cos.shape} "
                f"and {sin.shape}"
            )
        if min(cos.shape) < 1:
            # An empty series has no mean to evaluate: every later use would fail or
            # silently produce empty matrices.
            raise FloquetInputError(
                "Fourier coefficients need at least the constant term and a 1 × 1 matrix "
                f"(shape (H+1, n, m) with H+1, n, m ≥ 1); got {cos.shape}"
            )
        if not (np.all(np.isfinite(cos)) and np.all(np.isfinite(sin))):
            raise FloquetInputError("Fourier coefficients must be finite")
        if np.any(sin[0] != 0.0):
            raise FloquetInputError("sin[0] multiplies sin(0) and must be zero")
        # Copies: the caller's arrays stay writable, ours cannot change behind our back.
        cos = np.array(cos)
        sin = np.array(sin)
        cos.setflags(write=False)
        sin.setflags(write=False)
        object.__setattr__(self, "cos", cos)
        object.__setattr__(self, "sin", sin)
        object.__setattr__(self, "period", period)

    # ------------------------------------------------------------------ shape
    @property
    def shape(self) -> tuple[int, int]:
        """Shape (n, m) of the matrix."""
        return self.cos.shape[1], self.cos.shape[2]

    @property
    def num_harmonics(self) -> int:
        """H, the highest harmonic kept (the series has H + 1 cosine terms)."""
        return self.cos.shape[0] - 1

    @property
    def omega(self) -> float:
        """Fundamental angular frequency 2π/T."""
        return 2.0 * math.pi / self.period

    def active_harmonics(self, rtol: float = 0.0) -> NDArray[np.int64]:
        """Harmonic numbers k whose coefficients are not (relatively) zero."""
        mag = np.maximum(np.abs(self.cos).max(axis=(1, 2)), np.abs(self.sin).max(axis=(1, 2)))
        scale = mag.max() if mag.size else 0.0
        return np.flatnonzero(mag > rtol * scale) if scale > 0 else np.zeros(0, dtype=np.int64)

    def repeats(self) -> int:
        """How many times the function repeats within one period.

        The greatest common divisor of the harmonics present (1 for a constant series):
        a series with only harmonics 0, 3, 6 repeats 3 times, so one third of the
        period determines it.
        """
        ks = [int(k) for k in self.active_harmonics() if k > 0]
        return reduce(math.gcd, ks) if ks else 1

    @property
    def is_constant(self) -> bool:
        """True when only the mean is non-zero."""
        return bool(np.all(self.active_harmonics() == 0))

    # ------------------------------------------------------------ evaluation
    def __call__(self, t: ArrayLike) -> NDArray[np.float64]:
        """Evaluate at t.

        Parameters
        ----------
        t : float or array_like, shape (s,)
            Times.

        Returns
        -------
        ndarray, shape (n, m) for scalar t, else (s, n, m)
        """
        t_arr = np.asarray(t, dtype=float)
        ts = np.atleast_1d(t_arr)
        k = np.arange(self.num_harmonics + 1)
        phase = np.multiply.outer(ts, k * self.omega)
        out = np.tensordot(np.cos(phase), self.cos, axes=(1, 0))
        out += np.tensordot(np.sin(phase), self.sin, axes=(1, 0))
        return out[0] if t_arr.ndim == 0 else out

    def derivative(self) -> FourierSeries:
        """The series of dX/dt."""
        k = np.arange(self.num_harmonics + 1)[:, None, None] * self.omega
        return FourierSeries(cos=k * self.sin, sin=-k * self.cos, period=self.period)

    def mean(self) -> NDArray[np.float64]:
        """Average over one period, shape (n, m)."""
        return np.array(self.cos[0])

    # ---------------------------------------------------------- construction
    @classmethod
    def constant(cls, value: ArrayLike, period: float) -> FourierSeries:
        """A constant matrix as a series with only the mean."""
        v = real_array(value, "constant Fourier coefficient", "(n, m)")[None]
        return cls(cos=v, sin=np.zeros_like(v), period=period)

    @classmethod
    def from_samples(cls, values: ArrayLike, period: float) -> FourierSeries:
        """Exact series of a trigonometric polynomial sampled at N uniform points.

        Parameters
        ----------
        values : array_like, shape (N, n, m)
            X(t_j) at t_j = j T / N, j = 0 … N-1.
        period : float
            T.

        Returns
        -------
        FourierSeries
            Harmonics 0 … N//2 - 1 (the Nyquist term is dropped: a caller that needs
            it has sampled too coarsely).
        """
        v = real_array(values, "Fourier samples", "(N, n, m)")
        if v.ndim != 3 or v.shape[0] < 1:
            raise FloquetInputError(
                f"Fourier samples must have shape (N, n, m) with N ≥ 1; got {v.shape}"
            )
        num = v.shape[0]
        spec = np.fft.rfft(v, axis=0) / num
        h = num // 2 - 1 if num % 2 == 0 else num // 2
        cos = 2.0 * spec.real[: h + 1]
        sin = -2.0 * spec.imag[: h + 1]
        cos[0] = spec.real[0]
        sin[0] = 0.0
        return cls(cos=cos, sin=sin, period=period)

    def trimmed(self, atol: float) -> FourierSeries:
        """Drop trailing harmonics whose coefficients are all below ``atol``."""
        mag = np.maximum(np.abs(self.cos).max(axis=(1, 2)), np.abs(self.sin).max(axis=(1, 2)))
        keep = np.flatnonzero(mag > atol)
        top = int(keep[-1]) if keep.size else 0
        cos = np.where(np.abs(self.cos[: top + 1]) > atol, self.cos[: top + 1], 0.0)
        sin = np.where(np.abs(self.sin[: top + 1]) > atol, self.sin[: top + 1], 0.0)
        return FourierSeries(cos=cos, sin=sin, period=self.period)

    def padded(self, num_harmonics: int) -> FourierSeries:
        """The same series with zero coefficients up to ``num_harmonics``."""
        extra = num_harmonics - self.num_harmonics
        if extra <= 0:
            return self
        pad = ((0, extra), (0, 0), (0, 0))
        return FourierSeries(np.pad(self.cos, pad), np.pad(self.sin, pad), self.period)


def check_period(period: object, what: str = "period") -> float:
    """A period as a float, or FloquetInputError naming ``what``.

    Python and numpy ints and floats are accepted. Strings are refused rather than
    parsed (``"6.28"`` is almost always a configuration mistake), and so are bools,
    which Python would otherwise read as 1 or 0, and complex numbers.

    Parameters
    ----------
    period : object
        The candidate period T.
    what : str
        How the message names it.

    Returns
    -------
    float
        T, finite and > 0.

    Raises
    ------
    FloquetInputError
        If period is not a real number, or not finite and > 0.
    """
    refused = isinstance(period, (bool, np.bool_, str, bytes, complex, np.complexfloating))
    if isinstance(period, np.ndarray):
        # float() of a sized or complex array warns (an error under -W error).
        refused = refused or period.ndim != 0 or period.dtype.kind not in "iuf"
    if not refused:
        try:
            value = float(period)  # type: ignore[arg-type]
        except (TypeError, ValueError, OverflowError):
            refused = True
    if refused:
        raise FloquetInputError(f"{what} must be a real number (an int or a float), got {period!r}")
    if not (math.isfinite(value) and value > 0):
        raise FloquetInputError(f"{what} must be finite and > 0, got {period!r}")
    return value


def real_array(value: object, what: str, shape: str) -> NDArray[np.float64]:
    """``value`` as a float array, or FloquetInputError naming ``what``.

    Numbers of any real dtype (bool, int, float) are accepted. A complex array is
    accepted only when every imaginary part is exactly zero, since it then holds a
    real matrix exactly; any non-zero imaginary part is refused, never dropped.
    Strings, ragged nested lists and numbers beyond double precision are refused.
    The result may share memory with ``value``; copy it before freezing it.

    Parameters
    ----------
    value : object
        The candidate array.
    what : str
        How the message names it (e.g. "stiffness").
    shape : str
        The expected shape, for the message (e.g. "(n, n)").

    Returns
    -------
    ndarray of float
        The values; the shape is not checked here.

    Raises
    ------
    FloquetInputError
        If ``value`` is not an array of real numbers.
    """
    expected = f"{what} must be a real {shape} array of numbers"
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError, OverflowError) as err:
        raise FloquetInputError(
            f"{expected} (a nested list must not be ragged); got {value!r:.80}: {err}"
        ) from None
    kind = arr.dtype.kind
    if kind == "c":
        if np.any(arr.imag != 0.0):
            raise FloquetInputError(
                f"{what} must be real; got complex entries (largest imaginary part "
                f"{np.max(np.abs(arr.imag)):.3g}), which would be silently dropped"
            )
        arr = arr.real
    elif kind == "O":
        # Python ints beyond int64, Fractions and the like arrive as objects; strings
        # among them are refused rather than parsed, as in a string array, and None
        # rather than read as NaN.
        if any(x is None or isinstance(x, (str, bytes)) for x in arr.flat):
            raise FloquetInputError(f"{expected}; got strings or None in {value!r:.80}")
        try:
            arr = arr.astype(float)
        except (TypeError, ValueError, OverflowError) as err:
            raise FloquetInputError(f"{expected}; got {value!r:.80}: {err}") from None
    elif kind not in "biuf":
        raise FloquetInputError(f"{expected}; got {value!r:.80} (dtype {arr.dtype})")
    return np.asarray(arr, dtype=float)
