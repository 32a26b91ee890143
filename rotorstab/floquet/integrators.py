"""Floquet transition matrices by scipy's ``solve_ivp`` integrators, single- or N-pass."""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from rotorstab.errors import ConvergenceError, FloquetInputError
from rotorstab.floquet.base import FloquetMethod, Transition
from rotorstab.floquet.system import PeriodicSystem

__all__ = [
    "BDF",
    "DOP853",
    "LSODA",
    "RK45",
    "Radau",
    "ScipyIntegrator",
    "tolerances_for",
]

#: The documented tolerance rule: solve_ivp gets rtol = RTOL_PER_TOL * tol and
#: atol = ATOL_PER_TOL * tol. The local error control of solve_ivp bounds each step's
#: error, and errors accumulate over the period and are amplified by the growing
#: modes; the factors were calibrated on the rotor and Mathieu problems so that the
#: real parts of the exponents are within tol for tol = 1e-4 ... 1e-10 (verified in
#: tests/test_floquet_accuracy.py).
RTOL_PER_TOL = 0.01
ATOL_PER_TOL = 0.01
#: solve_ivp refuses rtol below 100 machine epsilons.
_MIN_RTOL = 2.3e-14


def tolerances_for(tol: float) -> tuple[float, float]:
    """The (rtol, atol) that the integrators use for a target exponent accuracy ``tol``."""
    rtol = max(RTOL_PER_TOL * tol, _MIN_RTOL)
    atol = max(ATOL_PER_TOL * tol, 1e-300)
    return rtol, atol


class ScipyIntegrator(FloquetMethod):
    """Φ(T) by integrating x' = A(t) x with :func:`scipy.integrate.solve_ivp`.

    Options
    -------
    passes : {"single", "n"}
        ``"single"``: one integration of the N×N matrix equation Φ' = AΦ, Φ(0) = I.
        ``"n"``: N integrations, one per unit initial condition (the classical
        N-pass scheme).
    rtol, atol : float, optional
        Override the tolerance rule :func:`tolerances_for`.
    """

    solver: ClassVar[str]
    implicit: ClassVar[bool] = False
    options: ClassVar[dict[str, Any]] = {"passes": "single", "rtol": None, "atol": None}

    def __init__(self, **options: Any) -> None:
        super().__init__(**options)
        if self.config["passes"] not in ("single", "n"):
            raise FloquetInputError(
                f"passes must be 'single' or 'n', got {self.config['passes']!r}"
            )
        # Checked here, before any work: solve_ivp would raise a TypeError for a string
        # and silently clip a negative or tiny value (with a warning) at every point.
        for key, high in (("rtol", 1.0), ("atol", math.inf)):
            value = self.config[key]
            if value is None:
                continue
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float)
                or not (0.0 < value < high)
                or (key == "rtol" and value < _MIN_RTOL)
            ):
                allowed = f"a number in [{_MIN_RTOL:g}, 1)" if key == "rtol" else "a number > 0"
                raise FloquetInputError(f"{key} must be None or {allowed}, got {value!r}")
            self.config[key] = float(value)

    def transition(self, system: PeriodicSystem, t_end: float, tol: float) -> Transition:
        """Integrate over [0, t_end] from the identity."""
        rtol, atol = tolerances_for(tol)
        rtol = self.config["rtol"] if self.config["rtol"] is not None else rtol
        atol = self.config["atol"] if self.config["atol"] is not None else atol
        N = system.state_dim
        state_matrix = system.prepared("state-matrix", lambda: _fast_state_matrix(system))
        if system.order == 2:
            # Fails early, with a clear message, when M is singular (once per system).
            system.prepared(
                ("mass-check", t_end), lambda: system.state_matrix(np.linspace(0.0, t_end, 5))
            )
        if self.config["passes"] == "single":
            eye = np.eye(N)

            def rhs(t: float, x: NDArray[np.float64]) -> NDArray[np.float64]:
                return (state_matrix(t) @ x.reshape(N, N)).ravel()

            def jac(t: float, x: NDArray[np.float64]) -> NDArray[np.float64]:
                return np.kron(state_matrix(t), eye)

            columns = [(eye.ravel(), rhs, jac)]
        else:

            def rhs(t: float, x: NDArray[np.float64]) -> NDArray[np.float64]:
                return state_matrix(t) @ x

            def jac(t: float, x: NDArray[np.float64]) -> NDArray[np.float64]:
                return state_matrix(t)

            columns = [(np.eye(N)[:, j], rhs, jac) for j in range(N)]

        # Imported here: scipy.integrate costs ~0.15 s, paid by every sweep worker
        # at start-up although most sweeps never integrate.
        from scipy.integrate import solve_ivp

        parts = []
        nfev = 0
        for x0, f, j in columns:
            kwargs = {"jac": j} if self.implicit else {}
            sol = solve_ivp(f, (0.0, t_end), x0, method=self.solver, rtol=rtol, atol=atol, **kwargs)
            if sol.status != 0:
                raise ConvergenceError(f"{self.name}: {sol.message}")
            nfev += int(sol.nfev)
            parts.append(sol.y[:, -1])
        if self.config["passes"] == "single":
            phi = parts[0].reshape(N, N)
        else:
            phi = np.column_stack(parts)
        return Transition(
            phi=phi,
            work={"nfev": nfev, "passes": len(columns)},
            error_estimate=tol,
        )


def _fast_state_matrix(system: PeriodicSystem):
    """A callable t -> A(t) that avoids re-solving with M when it can."""
    series = system.state_fourier()
    if series is None:
        return system.state_matrix
    if series.is_constant:
        a0 = series.mean()
        return lambda t: a0
    cos, sin = series.cos, series.sin
    k_omega = np.arange(series.num_harmonics + 1) * series.omega

    def state_matrix(t: float) -> NDArray[np.float64]:
        phase = k_omega * t
        return np.tensordot(np.cos(phase), cos, axes=1) + np.tensordot(np.sin(phase), sin, axes=1)

    return state_matrix


class RK45(ScipyIntegrator):
    """Explicit Runge-Kutta 5(4) (Dormand-Prince)."""

    name = "rk45"
    solver = "RK45"


class DOP853(ScipyIntegrator):
    """Explicit Runge-Kutta 8(5,3) (Dormand-Prince)."""

    name = "dop853"
    solver = "DOP853"


class Radau(ScipyIntegrator):
    """Implicit Runge-Kutta Radau IIA, order 5."""

    name = "radau"
    solver = "Radau"
    implicit = True


class BDF(ScipyIntegrator):
    """Backward differentiation formulas of variable order (Gear's method)."""

    name = "bdf"
    solver = "BDF"
    implicit = True


class LSODA(ScipyIntegrator):
    """Adams/BDF switching (ODEPACK's LSODA); Adams-Moulton on non-stiff problems."""

    name = "lsoda"
    solver = "LSODA"
    implicit = True
