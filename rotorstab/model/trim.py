"""Uniform momentum inflow and the moment trim of the isolated blade (docs/model.md).

The trim is a constant flap β₀ and lag ζ₀ with controls θ₀, θ₁c, θ₁s solving the five
ψ-averaged equations of docs/model.md ("Inflow and moment trim"). At zero rates and constant
(β₀, ζ₀) every integrand is a trigonometric polynomial in ψ: U_T, U_P and θ are of
degree 1, so F_z, M_β, M_ζ are of degree 3 and M_β cos ψ, M_β sin ψ of degree 4. The
N-point uniform rule is exact for degree ≤ N − 1, so :data:`TRIM_SAMPLES` = 8 points
give the averages exactly (a test checks against 64 points). With elastic coupling the
springs depend on sin θ and on 1/Δ(θ), which are no trigonometric polynomials; their
harmonics decay geometrically, slowly where ω_β0 is small (Δ has a pole near the real
θ axis). The averages then use :data:`ELASTIC_SAMPLES` points, and the solution is
checked on 4× as many: where they differ the trim is solved again on the finer rule
(up to :data:`MAX_ELASTIC_SAMPLES`).

``trim: moment`` is solved here; ``moment-periodic`` and ``fixed``, whose trim state is
a periodic orbit, by :mod:`rotorstab.model.orbit`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rotorstab.errors import ConfigError, ConvergenceError
from rotorstab.model.aerodynamics import moments_and_thrust, pitch
from rotorstab.model.options import (
    coupled_pitch,
    inertia_terms,
    spring_moments,
    static_terms,
    uses_elastic_coupling,
)
from rotorstab.model.parameters import LIFT_SLOPE, RotorParameters

__all__ = [
    "TRIM_SAMPLES",
    "TrimState",
    "angle_reasons",
    "inflow_ratio",
    "linear_trim",
    "trim",
    "trim_residual",
    "validity_reasons",
]

#: Uniform azimuth samples for the trim averages: exact for integrands of degree ≤ 7 (4 needed).
TRIM_SAMPLES = 8
_PSI = 2.0 * np.pi * np.arange(TRIM_SAMPLES) / TRIM_SAMPLES
_COS, _SIN = np.cos(_PSI), np.sin(_PSI)
#: Samples of the averages when the springs depend on the pitch (elastic coupling).
ELASTIC_SAMPLES = 32
MAX_ELASTIC_SAMPLES = 2048


def _rule(samples: int) -> tuple[NDArray, NDArray, NDArray]:
    psi = 2.0 * np.pi * np.arange(samples) / samples
    return psi, np.cos(psi), np.sin(psi)


# Complex-step size: far below rounding of O(1) quantities, far above underflow.
_STEP = 1e-30


@dataclass(frozen=True)
class TrimState:
    """The trimmed steady state of one operating point.

    Attributes
    ----------
    theta0, theta1c, theta1s : float
        Collective and cyclic pitch (rad), θ = θ₀ + θ₁c cos ψ + θ₁s sin ψ.
    beta0, zeta0 : float
        Steady flap (up positive) and lag (lead positive) angles (rad).
    inflow : float
        Inflow ratio λ = −λ_i (positive up, so negative when thrusting).
    residual : float
        Max abs of the five trim equations at the solution (for a periodic orbit: of
        the equations of motion at every azimuth, and of its side conditions).
    iterations : int
        Newton iterations taken.
    orbit : Orbit or None
        The periodic trim orbit q_e(ψ) (``trim`` ``moment-periodic`` or ``fixed``);
        None for the constant-state moment trim. β₀, ζ₀ are then its means.
    ct_sigma : float or None
        The thrust coefficient over solidity the trim produces (given for moment
        trims, an output of ``fixed``).
    validity : tuple of str
        Why the trim is outside the small-angle model (docs/model-options.md, "Validity"); empty
        when it is inside.
    """

    theta0: float
    theta1c: float
    theta1s: float
    beta0: float
    zeta0: float
    inflow: float
    residual: float = 0.0
    iterations: int = 0
    orbit: Any = None
    ct_sigma: float | None = None
    validity: tuple[str, ...] = ()

    @property
    def unknowns(self) -> NDArray[np.float64]:
        """(θ₀, θ₁c, θ₁s, β₀, ζ₀), shape (5,)."""
        return np.array([self.theta0, self.theta1c, self.theta1s, self.beta0, self.zeta0])


def inflow_ratio(params: RotorParameters) -> float:
    """Uniform momentum inflow λ = −λ_i at zero shaft angle.

    λ_i = C_T / (2√(μ² + λ_i²)) is a quadratic in λ_i², solved in closed form:
    λ_i² = (√(μ⁴ + C_T²) − μ²)/2, written without cancellation as
    (C_T²/2) / (μ² + √(μ⁴ + C_T²)).

    Returns
    -------
    float
        λ (negative).
    """
    ct = params.thrust_coefficient
    mu2 = params.mu * params.mu
    lam_i2 = 0.5 * ct * ct / (mu2 + np.sqrt(mu2 * mu2 + ct * ct))
    return -np.sqrt(lam_i2)  # float for scalars; also works on arrays of points


def trim_residual(
    x: NDArray, params: RotorParameters, inflow: float, samples: int | None = None
) -> NDArray:
    """The five trim equations of docs/model.md at unknowns x = (θ₀, θ₁c, θ₁s, β₀, ζ₀).

    Parameters
    ----------
    x : ndarray, shape (..., 5)
        Unknowns; real or complex (complex-step differentiation).
    params : RotorParameters
        The operating point.
    inflow : float
        λ.

    Returns
    -------
    ndarray, shape (..., 5)
        (a/2)⟨∫F_z⟩ − C_T/σ, p²β₀ − ⟨M_β⟩, ⟨M_β cos ψ⟩, ⟨M_β sin ψ⟩, ω_ζ²ζ₀ − ⟨M_ζ⟩.
    """
    x = np.asarray(x)
    # A trailing ψ axis on every unknown; the averages keep it (keepdims) so that
    # parameters given as arrays of shape (P, 1, 1) broadcast over a batch of points.
    th0, th1c, th1s, b0, z0 = (x[..., j, None] for j in range(5))
    if samples is None:
        samples = ELASTIC_SAMPLES if uses_elastic_coupling(params) else TRIM_SAMPLES
    if samples != TRIM_SAMPLES and uses_elastic_coupling(params):
        return _elastic_residual(params, inflow, samples, th0, th1c, th1s, b0, z0)
    psi, cos, sin = (_PSI, _COS, _SIN) if samples == TRIM_SAMPLES else _rule(samples)
    theta = coupled_pitch(params, pitch(psi, th0, th1c, th1s), b0, z0)
    m_beta, m_zeta, thrust = moments_and_thrust(params, b0, z0, psi, theta, inflow)
    static = static_terms(params, b0, z0, theta)
    if static is not None:
        # General form (docs/model-options.md, "Moment trim, general form"): ⟨R_β⟩, −⟨R_β cos ψ⟩,
        # −⟨R_β sin ψ⟩, ⟨R_ζ⟩ with R = I + S − M at constant state; the signs keep the
        # baseline's equations where the options vanish.
        flap = static[0] - m_beta
        lag = static[1] - m_zeta
        return np.concatenate(
            [
                thrust.mean(axis=-1, keepdims=True) - params.ct_sigma,
                flap.mean(axis=-1, keepdims=True),
                -(flap * cos).mean(axis=-1, keepdims=True),
                -(flap * sin).mean(axis=-1, keepdims=True),
                lag.mean(axis=-1, keepdims=True),
            ],
            axis=-1,
        )
    return np.concatenate(
        [
            thrust.mean(axis=-1, keepdims=True) - params.ct_sigma,
            params.p**2 * b0 - m_beta.mean(axis=-1, keepdims=True),
            (m_beta * _COS).mean(axis=-1, keepdims=True),
            (m_beta * _SIN).mean(axis=-1, keepdims=True),
            params.omega_zeta**2 * z0 - m_zeta.mean(axis=-1, keepdims=True),
        ],
        axis=-1,
    )


def _elastic_residual(
    params: Any,
    inflow: Any,
    samples: int,
    th0: NDArray,
    th1c: NDArray,
    th1s: NDArray,
    b0: NDArray,
    z0: NDArray,
) -> NDArray:
    """:func:`trim_residual` with elastic coupling, on the ``samples``-point rule.

    Only the springs need the fine rule: at constant (β₀, ζ₀) the aerodynamic
    integrands (and the inertia terms) are trigonometric polynomials of degree ≤ 4, so
    the 8-point rule gives their averages exactly, and the same averages as every
    finer rule (to rounding). The springs, which hold sin θ, cos θ and 1/Δ(θ), are
    averaged on ``samples`` points.
    """  # fmt: skip
    theta = coupled_pitch(params, pitch(_PSI, th0, th1c, th1s), b0, z0)
    m_beta, m_zeta, thrust = moments_and_thrust(params, b0, z0, _PSI, theta, inflow)
    i_beta, i_zeta = inertia_terms(params, (b0, z0), (0.0, 0.0), (0.0, 0.0))
    psi, cos, sin = _rule(samples)
    theta = coupled_pitch(params, pitch(psi, th0, th1c, th1s), b0, z0)
    s_beta, s_zeta = spring_moments(params, b0, z0, theta)
    # R = I + S − M at constant state (I is constant in ψ): the rows of trim_residual.
    flap = i_beta + s_beta.mean(axis=-1, keepdims=True) - m_beta.mean(axis=-1, keepdims=True)
    flap_cos = (s_beta * cos).mean(axis=-1, keepdims=True) - (m_beta * _COS).mean(
        axis=-1, keepdims=True
    )
    flap_sin = (s_beta * sin).mean(axis=-1, keepdims=True) - (m_beta * _SIN).mean(
        axis=-1, keepdims=True
    )
    lag = i_zeta + s_zeta.mean(axis=-1, keepdims=True) - m_zeta.mean(axis=-1, keepdims=True)
    return np.concatenate(
        [
            thrust.mean(axis=-1, keepdims=True) - params.ct_sigma,
            flap * np.ones_like(flap_cos),
            -flap_cos,
            -flap_sin,
            lag * np.ones_like(flap_cos),
        ],
        axis=-1,
    )


def linear_trim(params: RotorParameters, inflow: float) -> NDArray[np.float64]:
    """Linearized closed-form trim, the Newton first guess.

    Small angles, U_T = r + μ sin ψ, U_P = λ_i + μβ₀ cos ψ, drag neglected in the flap
    and thrust equations (docs/model.md's hover form θ₀ = 6(C_T/σ)/a + 1.5λ_i,
    β₀ = (γ/8)(θ₀ − 4λ_i/3)/p² is the μ = 0 case).

    Returns
    -------
    ndarray, shape (5,) (or (P, 5) for parameters given as arrays of shape (P,))
        (θ₀, θ₁c, θ₁s, β₀, ζ₀).
    """
    mu, lam_i = params.mu, -inflow
    half_gamma = 0.5 * params.gamma
    # Thrust and sine-flap equations are linear in (θ₀, θ₁s): Cramer's rule, which
    # also works elementwise on arrays of points.
    a11, a12 = 1.0 / 3.0 + 0.5 * mu * mu, 0.5 * mu
    a21, a22 = mu / 3.0, 0.125 + 0.1875 * mu * mu
    r1, r2 = 2.0 * params.ct_sigma / LIFT_SLOPE + 0.5 * lam_i, 0.25 * mu * lam_i
    det = a11 * a22 - a12 * a21
    th0, th1s = (r1 * a22 - a12 * r2) / det, (a11 * r2 - a21 * r1) / det
    b0 = half_gamma * (0.25 * th0 * (1 + mu * mu) + th1s * mu / 3.0 - lam_i / 3.0) / params.p**2
    th1c = 8.0 * mu * b0 / (3.0 * (2.0 + mu * mu))
    induced = th0 * lam_i / 3.0 + 0.25 * th1s * mu * lam_i + th1c * mu * b0 / 6.0
    profile = 0.25 * params.drag_ratio * (1.0 + mu * mu)
    z0 = half_gamma * (0.5 * lam_i**2 + 0.25 * (mu * b0) ** 2 - induced - profile)
    return np.stack(np.broadcast_arrays(th0, th1c, th1s, b0, z0 / params.omega_zeta**2), axis=-1)


def trim(params: RotorParameters, *, tol: float = 1e-12, max_iter: int = 30) -> TrimState:
    """Solve the moment trim by Newton's method with an exact (complex-step) Jacobian.

    Parameters
    ----------
    params : RotorParameters
        The operating point.
    tol : float
        Required max abs residual of the five equations.
    max_iter : int
        Newton iterations allowed.

    Returns
    -------
    TrimState

    Raises
    ------
    ConvergenceError
        When the residual does not fall below ``tol``; the message names the point.
    """
    if not isinstance(params, RotorParameters):
        raise ConfigError(f"trim needs a RotorParameters, got {type(params).__name__}")
    try:
        # A non-finite residual ends the iteration below (as a ConvergenceError); the
        # arithmetic leading to it need not warn as well.
        with np.errstate(all="ignore"):
            if params.trim != "moment":
                from rotorstab.model.orbit import orbit_trim

                return orbit_trim(params)
            state = _newton(params, tol, max_iter)
            if uses_elastic_coupling(params):
                state = _elastic_check(params, state, tol, max_iter)
    except (ZeroDivisionError, OverflowError, FloatingPointError) as error:
        # Legal but extreme values (p or ω_ζ near 1e-300: p² underflows) break the
        # arithmetic itself; that is a trim that cannot be found, said as such.
        raise ConvergenceError(
            f"trim failed ({error}) at {_describe(params)}; p and omega_zeta that small "
            "are outside what double precision can trim"
        ) from None
    return replace(state, ct_sigma=params.ct_sigma, validity=validity_reasons(params, state))


def validity_reasons(params: RotorParameters, state: TrimState) -> tuple[str, ...]:
    """Why a constant-state trim is outside the small-angle model (docs/model-options.md).

    |β| or |ζ| above :data:`ANGLE_LIMIT` or the instantaneous pitch above
    :data:`PITCH_LIMIT` anywhere on the azimuth; () when the trim is inside.
    """
    # At constant (β₀, ζ₀) the pitch is a constant plus one harmonic: its largest
    # magnitude over ψ is |constant| + amplitude, exactly.
    constant = coupled_pitch(params, state.theta0, state.beta0, state.zeta0)
    max_theta = abs(float(constant)) + math.hypot(state.theta1c, state.theta1s)
    return angle_reasons(abs(state.beta0), abs(state.zeta0), max_theta)


#: Small-angle limits of the aerodynamics (rad): flap and lag, and pitch (docs/model.md).
ANGLE_LIMIT = 0.5
PITCH_LIMIT = 0.8


def angle_reasons(max_beta: float, max_zeta: float, max_theta: float) -> tuple[str, ...]:
    """The validity reasons for the largest |β|, |ζ|, |θ| of a trim over the azimuth."""
    out = []
    for name, value, limit in (
        ("beta", max_beta, ANGLE_LIMIT),
        ("zeta", max_zeta, ANGLE_LIMIT),
        ("theta", max_theta, PITCH_LIMIT),
    ):
        if not value <= limit:
            out.append(
                f"trim |{name}| reaches {value:.3g} rad > {limit:g}: outside the small-angle model"
            )
    return tuple(out)


def _elastic_check(
    params: RotorParameters, state: TrimState, tol: float, max_iter: int
) -> TrimState:
    """Re-solve on finer azimuth rules until a 4× finer rule confirms the residual."""
    samples = ELASTIC_SAMPLES
    while True:
        finer = trim_residual(state.unknowns, params, state.inflow, 4 * samples)
        check = float(np.max(np.abs(finer)))
        if check < tol:
            return replace(state, residual=max(state.residual, check))
        samples *= 4
        if samples > MAX_ELASTIC_SAMPLES:
            raise ConvergenceError(
                f"trim averages not resolved by {MAX_ELASTIC_SAMPLES} azimuths (residual "
                f"{check:.3g}) at {_describe(params)}"
            )
        state = _newton(params, tol, max_iter, samples)


def complex_step_newton(
    equations: Any, x: NDArray, tol: float, max_iter: int, *, floor: bool = False
) -> tuple[NDArray, float, int]:
    """Newton's method on real equations with the Jacobian by complex steps.

    ``equations(X)`` takes the rows of X = x + i h I (one unknown perturbed per row) and
    returns the residuals row by row: their real part is the residual itself (the O(h²)
    change is far below rounding), their imaginary part / h a column of the Jacobian. A
    step that raises the residual is halved back towards the last point. With
    ``floor``, a residual within 1e3 tol that no longer halves is the rounding floor:
    the point is returned as it is.

    Returns
    -------
    x, residual, iterations
        The solution and its largest residual, or (last point, last accepted residual,
        -1) when Newton fails (non-finite residual, singular Jacobian, no step left to
        halve, or ``max_iter`` steps).
    """
    probe = 1j * _STEP * np.eye(x.size)
    norm, x_prev = math.inf, x
    for iteration in range(max_iter + 1):
        f = equations(x + probe)
        res = f[0].real
        new_norm = float(np.max(np.abs(res)))
        if not math.isfinite(new_norm):
            break
        if new_norm < tol:
            return x, new_norm, iteration
        if new_norm > norm:  # Newton overshot: halve the step back towards the last point
            if np.max(np.abs(x - x_prev)) < 1e-15:
                break
            x = x_prev + 0.5 * (x - x_prev)
            continue
        if floor and new_norm > 0.5 * norm and norm < 1e3 * tol:
            return x, new_norm, iteration  # at the rounding floor: no more progress
        norm = new_norm
        jac = f.imag.T / _STEP
        try:
            step = np.linalg.solve(jac, -res)
        except np.linalg.LinAlgError:
            break
        x_prev = x
        x = x + step
    return x, norm, -1


def _newton(
    params: RotorParameters, tol: float, max_iter: int, samples: int | None = None
) -> TrimState:
    inflow = float(inflow_ratio(params))
    x, norm, iterations = complex_step_newton(
        lambda probes: trim_residual(probes, params, inflow, samples),
        linear_trim(params, inflow), tol, max_iter,
    )  # fmt: skip
    if iterations >= 0:
        return TrimState(*map(float, x), inflow=inflow, residual=norm, iterations=iterations)
    raise ConvergenceError(
        f"trim did not converge to residual < {tol:g} in {max_iter} Newton iterations "
        f"(last residual {norm:.3g}) at {_describe(params)}"
    )


def _describe(params: RotorParameters) -> str:
    return ", ".join(f"{k}={v}" for k, v in params.as_dict().items())
