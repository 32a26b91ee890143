"""Floquet transition matrices by scipy's ``solve_ivp`` integrators, single- or N-pass."""

from __future__ import annotations

import itertools
import math
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from rotorstab.errors import ConvergenceError, FloquetInputError
from rotorstab.floquet.base import FloquetMethod, Transition
from rotorstab.floquet.estimates import change_of, pieces_for_decay
from rotorstab.floquet.system import PeriodicSystem
from rotorstab.floquet.threads import limit_late_blas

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
#: real parts of the exponents are within tol for tol = 1e-4 ... 1e-10. Because that is
#: a calibration, not a bound, every run is checked against one 10x coarser: their
#: difference is the error estimate, and rtol and atol are divided by 10 until it is
#: below tol (verified in tests/test_floquet_accuracy.py and test_floquet_exact.py).
RTOL_PER_TOL = 0.01
ATOL_PER_TOL = 0.01
#: solve_ivp refuses rtol below 100 machine epsilons.
_MIN_RTOL = 2.3e-14
#: Right-hand-side evaluations one floquet() call may spend (all runs and passes):
#: ~20–60 s of solve_ivp. The rotor cases take 10²–10⁵; a period of 10⁶ oscillations
#: would take hours, and is refused with a ConvergenceError instead.
MAX_NFEV = 1_000_000


class _WorkLimitError(Exception):
    """Raised from inside solve_ivp's right-hand side when MAX_NFEV is spent."""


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
        Override the tolerance rule :func:`tolerances_for`: one run at exactly these
        tolerances, with no coarser run and an error estimate of NaN.

    The period is integrated in pieces, each from the identity, when the solution
    decays by more than e^3 over one (:func:`~rotorstab.floquet.estimates.pieces_for_decay`):
    atol is an absolute error and would otherwise swamp a decaying Φ. ``work`` holds
    ``nfev`` (all runs), ``passes`` and ``pieces``.
    """

    solver: ClassVar[str]
    implicit: ClassVar[bool] = False
    options: ClassVar[dict[str, Any]] = {"passes": "single", "rtol": None, "atol": None}
    option_allowed: ClassVar[dict[str, str]] = {
        "passes": "'single' or 'n'",
        "rtol": f"a number in [{_MIN_RTOL:g}, 1), or null (from tol)",
        "atol": "a number > 0, or null (from tol)",
    }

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
                or not isinstance(value, int | float | np.integer | np.floating)
                or not (0.0 < value < high)
                or (key == "rtol" and value < _MIN_RTOL)
            ):
                allowed = f"a number in [{_MIN_RTOL:g}, 1)" if key == "rtol" else "a number > 0"
                raise FloquetInputError(f"{key} must be None or {allowed}, got {value!r}")
            self.config[key] = float(value)

    def transition(self, system: PeriodicSystem, t_end: float, tol: float) -> Transition:
        """Integrate over [0, t_end] from the identity, checked against a coarser run."""
        fixed = self.config["rtol"] is not None or self.config["atol"] is not None
        rtol, atol = tolerances_for(tol)
        rtol = self.config["rtol"] if self.config["rtol"] is not None else rtol
        atol = self.config["atol"] if self.config["atol"] is not None else atol
        integrate = self._integrator(system, t_end)
        nfev = 0

        def run(rtol: float, atol: float, pieces: int) -> tuple[NDArray[np.float64], int]:
            # Pieces until the dominant solution decays by at most e^MAX_PIECE_DECAY
            # over each: atol is an absolute error, and it must stay small against the
            # solution, which starts from the identity on every piece.
            nonlocal nfev
            while True:
                phi, used = integrate(rtol, atol, pieces)
                nfev += used
                more = pieces_for_decay(phi, pieces)
                if more == pieces:
                    return phi, pieces
                pieces = more

        phi, pieces = run(rtol, atol, 1)
        work = {"nfev": 0, "passes": self._passes(system), "pieces": pieces}
        if fixed:
            # The caller chose the tolerances: one run, no estimate of its error.
            return Transition(phi=phi, work={**work, "nfev": nfev}, error_estimate=math.nan)
        # The estimate: the change from a run COARSER by 10 (the error of the coarser
        # run, which bounds that of the finer one when the error falls with rtol);
        # refined by 10 until it is below tol or rtol reaches its floor.
        coarse, _ = run(min(10.0 * rtol, 0.1), 10.0 * atol, pieces)
        estimate = change_of(phi, coarse, t_end)
        while estimate > tol and rtol > _MIN_RTOL:
            rtol, atol = max(rtol / 10.0, _MIN_RTOL), max(atol / 10.0, 1e-300)
            finer, pieces = run(rtol, atol, pieces)
            previous, estimate = estimate, change_of(finer, phi, t_end)
            phi = finer
            if estimate > 0.5 * previous:
                # Rounding, not the tolerance, limits the result now (seen for bdf and
                # radau near rtol = 1e-13, at 30 s a run): tightening further is futile.
                estimate = max(estimate, previous)
                break
        work.update(nfev=nfev, pieces=pieces)
        return Transition(phi=phi, work=work, error_estimate=estimate)

    def _passes(self, system: PeriodicSystem) -> int:
        return 1 if self.config["passes"] == "single" else system.state_dim

    def _integrator(self, system: PeriodicSystem, t_end: float):
        """A callable (rtol, atol, pieces) -> (Φ(t_end), nfev) for this system."""
        N = system.state_dim
        state_matrix = system.prepared("state-matrix", lambda: _fast_state_matrix(system))
        if system.order == 2:
            # Fails early, with a clear message, when M is singular (once per system).
            system.prepared(
                ("mass-check", t_end), lambda: system.state_matrix(np.linspace(0.0, t_end, 5))
            )
        budget = [MAX_NFEV]  # shared by every run of this call

        def spend() -> None:
            budget[0] -= 1
            if budget[0] < 0:
                raise _WorkLimitError

        if self.config["passes"] == "single":
            eye = np.eye(N)

            def rhs(t: float, x: NDArray[np.float64]) -> NDArray[np.float64]:
                spend()
                return (state_matrix(t) @ x.reshape(N, N)).ravel()

            def jac(t: float, x: NDArray[np.float64]) -> NDArray[np.float64]:
                return np.kron(state_matrix(t), eye)

            columns = [(eye.ravel(), rhs, jac)]
        else:

            def rhs(t: float, x: NDArray[np.float64]) -> NDArray[np.float64]:
                spend()
                return state_matrix(t) @ x

            def jac(t: float, x: NDArray[np.float64]) -> NDArray[np.float64]:
                return state_matrix(t)

            columns = [(np.eye(N)[:, j], rhs, jac) for j in range(N)]

        # Imported here: scipy.integrate costs ~0.15 s, paid by every sweep worker
        # at start-up although most sweeps never integrate.
        from scipy.integrate import solve_ivp

        limit_late_blas()  # its implicit methods factorize with scipy.linalg

        single = self.config["passes"] == "single"

        def integrate(rtol: float, atol: float, pieces: int) -> tuple[NDArray[np.float64], int]:
            nfev = 0
            phi = np.eye(N)
            bounds = np.linspace(0.0, t_end, pieces + 1)
            for t0, t1 in itertools.pairwise(bounds):
                parts = []
                for x0, f, j in columns:
                    kwargs = {"jac": j} if self.implicit else {}
                    try:
                        sol = solve_ivp(
                            f, (t0, t1), x0, method=self.solver, rtol=rtol, atol=atol, **kwargs
                        )
                    except _WorkLimitError:
                        raise ConvergenceError(
                            f"{self.name}: more than {MAX_NFEV:,} right-hand-side evaluations "
                            f"for one transition matrix at rtol = {rtol:.3g} (too many "
                            "oscillations per period, or too stiff for it); a Chebyshev "
                            "method or a looser tol may do"
                        ) from None
                    if sol.status != 0:
                        raise ConvergenceError(f"{self.name}: {sol.message}")
                    nfev += int(sol.nfev)
                    parts.append(sol.y[:, -1])
                piece = parts[0].reshape(N, N) if single else np.column_stack(parts)
                phi = piece if pieces == 1 else piece @ phi
            return phi, nfev

        return integrate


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
