"""Perturbation matrices of one blade about its trim, as exact Fourier series.

M = ∂R/∂q'', C = ∂R/∂q', K = ∂R/∂q of the residual R(q, q', q'', ψ) of
:func:`~rotorstab.model.aerodynamics.residual`, at q = (β₀, ζ₀), q' = q'' = 0, by complex
step (exact to rounding: no subtractive cancellation). With second-degree inertia M is
the identity; with ``exact`` inertia it is ∂R/∂q'' of the Lagrange terms (constant about
a constant trim, periodic along a periodic orbit). About the moment trim of the baseline
C(ψ) and K(ψ) are trigonometric polynomials (degree 3), so sampling them at N uniform
azimuths and taking the FFT gives their Fourier series exactly once N exceeds twice the
degree; with elastic coupling (sin θ) or along a periodic orbit they are smooth periodic
functions whose harmonics decay geometrically, and the same doubling stops once the
spectrum has fallen to rounding. :func:`exact_series` doubles N until the upper half of
the spectrum vanishes to rounding and then drops the rounding noise, so that
:meth:`FourierSeries.repeats` sees only the genuine harmonics.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rotorstab.errors import ConvergenceError
from rotorstab.floquet.fourier import FourierSeries
from rotorstab.floquet.system import PeriodicSystem
from rotorstab.model.aerodynamics import pitch, residual
from rotorstab.model.parameters import RotorParameters
from rotorstab.model.trim import TrimState, trim

__all__ = [
    "blade_jacobians",
    "blade_matrices",
    "blade_series",
    "blade_system",
    "column_block",
    "exact_series",
]

TWO_PI = 2.0 * math.pi
_STEP = 1e-30
# Six complex-step directions: β, ζ, β', ζ', β'', ζ'' (rows), broadcast against ψ (columns).
_DIRECTIONS = 1j * _STEP * np.eye(6)[:, :, None]
#: Coefficients below this fraction of the largest sample are FFT rounding noise.
NOISE_RTOL = 1e-14
# Azimuths (irrational multiples of 2π) at which the series are checked against direct
# Jacobians, so that a wrongly truncated series cannot pass silently.
_CHECK_PSI = TWO_PI * np.array([0.1234567, 0.5772157, 0.8660254])


def blade_jacobians(
    params: RotorParameters, trim_state: TrimState, psi: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Direct complex-step Jacobians of the blade residual at azimuths ψ.

    Parameters
    ----------
    params : RotorParameters
        The operating point.
    trim_state : TrimState
        The state linearized about (any state works; the trim is the physical one).
    psi : array_like, shape (N,)
        Azimuths (rad).

    Returns
    -------
    M, C, K : ndarray, shape (N, 2, 2)
        ∂R/∂q'', ∂R/∂q', ∂R/∂q with rows (R_β, R_ζ) and columns (β, ζ).
    """
    psi = np.atleast_1d(np.asarray(psi, dtype=float))
    d = _DIRECTIONS
    theta = pitch(psi, trim_state.theta0, trim_state.theta1c, trim_state.theta1s)
    if trim_state.orbit is None:
        q = (trim_state.beta0 + d[0], trim_state.zeta0 + d[1])
        dq, ddq = (d[2], d[3]), (d[4], d[5])
    else:  # along the periodic orbit q_e(ψ)
        q_e, dq_e, ddq_e = trim_state.orbit.states(psi)
        q = (q_e[0] + d[0], q_e[1] + d[1])
        dq, ddq = (dq_e[0] + d[2], dq_e[1] + d[3]), (ddq_e[0] + d[4], ddq_e[1] + d[5])
    r_beta, r_zeta = residual(params, q, dq, ddq, psi, theta, trim_state.inflow)
    # jac[n, i, j] = ∂R_i/∂x_j at psi[n]; x = (β, ζ, β', ζ', β'', ζ'').
    jac = np.stack([r_beta.imag, r_zeta.imag], axis=0).transpose(2, 0, 1) / _STEP
    return jac[:, :, 4:6], jac[:, :, 2:4], jac[:, :, 0:2]


def exact_series(
    sample: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    *,
    start: int = 16,
    max_samples: int = 4096,
    rtol: float = NOISE_RTOL,
) -> FourierSeries:
    """Exact Fourier series (period 2π) of a matrix trigonometric polynomial.

    Parameters
    ----------
    sample : callable
        ψ array of shape (N,) ↦ values of shape (N, n, m).
    start : int
        Initial number of uniform samples (a power of two).
    max_samples : int
        Give up beyond this many samples.
    rtol : float
        Coefficients below ``rtol`` times the largest sample magnitude are rounding
        noise and are set to zero.

    Returns
    -------
    FourierSeries
        With all harmonics up to the degree of the polynomial and no noise; checked
        against ``sample`` at three incommensurate azimuths (to 100 ``rtol``).

    Raises
    ------
    ConvergenceError
        When the spectrum does not terminate (or fails the check) within
        ``max_samples``.
    """
    num = start
    while num <= max_samples:
        psi = TWO_PI * np.arange(num) / num
        values = sample(psi)
        series = FourierSeries.from_samples(values, TWO_PI)
        atol = rtol * max(float(np.max(np.abs(values))), np.finfo(float).tiny)
        top = series.num_harmonics // 2 + 1
        mag = np.maximum(np.abs(series.cos[top:]).max(), np.abs(series.sin[top:]).max())
        if mag <= atol:
            series = series.trimmed(atol)
            # Guard against a spectrum that only looked terminated (aliasing).
            direct = sample(_CHECK_PSI)
            error = float(np.max(np.abs(series(_CHECK_PSI) - direct)))
            if error <= 100.0 * rtol * max(1.0, float(np.max(np.abs(direct)))):
                return series
        num *= 2
    raise ConvergenceError(
        f"the periodic coefficients are not a trigonometric polynomial resolved by "
        f"{max_samples} samples"
    )


def blade_matrices(
    params: RotorParameters, trim_state: TrimState
) -> tuple[FourierSeries, FourierSeries]:
    """Damping C(ψ) and stiffness K(ψ) of the blade perturbation equations.

    Parameters
    ----------
    params : RotorParameters
        The operating point.
    trim_state : TrimState
        The trim to linearize about.

    Returns
    -------
    C, K : FourierSeries
        Shape (2, 2), period 2π, rows (flap, lag equation), columns (Δβ, Δζ).

    """
    _, damping, stiffness = blade_series(params, trim_state)
    return damping, stiffness


def blade_series(
    params: RotorParameters, trim_state: TrimState
) -> tuple[FourierSeries | None, FourierSeries, FourierSeries]:
    """Mass, damping and stiffness M(ψ), C(ψ), K(ψ) of the blade perturbation equations.

    Returns
    -------
    M : FourierSeries or None
        None with second-degree inertia (M is the identity, exactly); otherwise the
        exact-inertia mass matrix, shape (2, 2).
    C, K : FourierSeries
        Shape (2, 2), period 2π, rows (flap, lag equation), columns (Δβ, Δζ).
    """
    with_mass = params.inertia != "second-degree"

    def sample(psi: NDArray[np.float64]) -> NDArray[np.float64]:
        m, c, k = blade_jacobians(params, trim_state, psi)
        return np.concatenate([c, k, m] if with_mass else [c, k], axis=2)

    both = exact_series(sample)
    mass = column_block(both, slice(4, 6)) if with_mass else None
    return mass, column_block(both, slice(0, 2)), column_block(both, slice(2, 4))


def column_block(series: FourierSeries, cols: slice) -> FourierSeries:
    """The column block ``cols`` of a matrix series, without trailing zero harmonics."""
    part = FourierSeries(series.cos[:, :, cols], series.sin[:, :, cols], series.period)
    return part.trimmed(0.0)


def blade_system(params: RotorParameters, trim_state: TrimState | None = None) -> PeriodicSystem:
    """The single-blade perturbation system M Δq'' + C(ψ) Δq' + K(ψ) Δq = 0.

    Parameters
    ----------
    params : RotorParameters
        The operating point (``blades`` is ignored).
    trim_state : TrimState, optional
        Computed by :func:`~rotorstab.model.trim.trim` when omitted.

    Returns
    -------
    PeriodicSystem
        Second order, n = 2, period 2π (ψ in rad), mass the identity (second-degree
        inertia) or the exact-inertia M(ψ); state order (Δβ, Δζ, Δβ', Δζ').
    """
    if trim_state is None:
        trim_state = trim(params)
    mass, damping, stiffness = blade_series(params, trim_state)
    return PeriodicSystem.from_fourier(
        TWO_PI, mass=np.eye(2) if mass is None else mass, damping=damping, stiffness=stiffness
    )
