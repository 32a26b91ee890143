r"""The constant-coefficient approximation: the system averaged over its period.

Kaza & Kvaternik (1979) judge forward-flight flap-lag stability from the equations
in the nonrotating (multi-blade) coordinates with their periodic coefficients replaced
by their averages over the period:

.. math:: \bar M \ddot y + \bar C \dot y + \bar K y = 0, \qquad
          \bar X = \frac{1}{T}\int_0^T X(t)\,dt,

(or :math:`\dot x = \bar A x` for a first-order system), whose exponents are the
eigenvalues of the constant state matrix. This is an approximation, not a Floquet
analysis: it is exact for a constant system (hover) and misses every parametric
effect of the periodic terms (it cannot see a Mathieu instability). Its result is
flagged (``FloquetResult.approximate``) and carries no error estimate (NaN): the
error is that of the model, measured only against a Floquet method
(``rotorstab compare``). It is meaningful for rotors in multi-blade coordinates with
b ≥ 3 (Kaza & Kvaternik: "significantly better than ... time averaging in the
rotating system"); for one or two blades the periodic terms do not shrink to higher
harmonics, and averaging in the rotating frame is a much cruder approximation.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rotorstab.errors import FloquetInputError
from rotorstab.floquet.base import FloquetMethod, Transition
from rotorstab.floquet.hill import constant_transition
from rotorstab.floquet.system import PeriodicSystem, _Coefficient

__all__ = ["Averaged", "averaged_system"]

Array = NDArray[np.float64]

#: A callable coefficient is averaged by the trapezoid rule (spectrally accurate for a
#: smooth periodic function), doubling the points until the mean changes by less than
#: this, relative to its size.
MEAN_RTOL = 1e-13
_MAX_POINTS = 4096


def _mean(coefficient: _Coefficient, period: float) -> Array:
    """Average of one coefficient over the period, shape (n, n)."""
    if coefficient.const is not None:
        return np.array(coefficient.const)
    if coefficient.series is not None:
        return coefficient.series.mean()
    points = 16
    previous = None
    while True:
        t = np.arange(points) * (period / points)
        mean = np.asarray(coefficient(t), dtype=float).mean(axis=0)
        scale = max(float(np.abs(mean).max()), 1e-300)
        if previous is not None and np.abs(mean - previous).max() <= MEAN_RTOL * scale:
            return mean
        if points >= _MAX_POINTS:
            return mean  # a non-smooth callable: the trapezoid rule's best
        previous, points = mean, 2 * points


def averaged_system(system: PeriodicSystem) -> PeriodicSystem:
    """The constant system with every coefficient replaced by its period average.

    Parameters
    ----------
    system : PeriodicSystem
        First or second order; Fourier or callable coefficients.

    Returns
    -------
    PeriodicSystem
        Constant, same order, size and period.
    """
    T = system.period
    if system.order == 1:
        return PeriodicSystem.from_first_order(_mean(system.coefficient("A"), T), T)
    means = [_mean(system.coefficient(r), T) for r in ("mass", "damping", "stiffness")]
    return PeriodicSystem.from_second_order(*means, T)


class Averaged(FloquetMethod):
    """Constant-coefficient approximation (Kaza & Kvaternik 1979); see the module docstring.

    Φ = expm(t_end Ā) of the averaged system, its exponents the eigenvalues of Ā
    (unambiguous frequencies); ``error_estimate`` is NaN and the result is flagged
    ``approximate``. A singular averaged mass matrix raises
    :class:`~rotorstab.errors.FloquetInputError`. No options; ``tol`` is not used.
    """

    name = "averaged"

    def transition(self, system: PeriodicSystem, t_end: float, tol: float) -> Transition:
        """Φ(t_end) of the averaged system (an approximation; tol is not used)."""
        constant = system.prepared("averaged", lambda: averaged_system(system))
        try:
            A = constant.state_matrix(0.0)
        except FloquetInputError as err:
            raise FloquetInputError(f"averaged: the averaged {err}") from None
        exact = constant_transition(A, t_end)
        return Transition(
            phi=exact.phi,
            work={},
            error_estimate=float("nan"),
            eigenvalues=exact.eigenvalues,
            exponents=exact.exponents,
            approximate=True,
        )
