r"""The periodic trim orbit: ``trim: fixed`` and ``trim: moment-periodic`` (docs/model-options.md).

The trim state is the 2π-periodic solution q_e(ψ) = (β_e, ζ_e) of the nonlinear
equations of motion R(q_e, q_e', q_e'', ψ) = 0 with every harmonic it has. It is found
by Fourier collocation (harmonic balance evaluated pseudo-spectrally): q_e is
represented by its values at N = 2H + 1 uniform azimuths ψ_j = 2πj/N, i.e. by the
trigonometric interpolant of degree H; its derivatives come from the exact spectral
differentiation matrix D (D² for q''), and Newton's method with a complex-step
Jacobian (exact: every unknown is probed at once) drives R(ψ_j) to zero at every node,
together with the side conditions:

- ``fixed``: the controls θ₀, θ₁c, θ₁s are given; the extra unknown is λ_i, with the
  momentum equation 2λ_i √(μ² + λ_i²) = C_T, C_T = σ (a/2)⟨∫₀¹ F_z(q_e, q_e', ψ) dr⟩;
- ``moment-periodic``: λ is the baseline's (C_T/σ given); the extra unknowns are the
  controls, with (a/2)⟨∫₀¹ F_z dr⟩ = C_T/σ and ⟨β_e cos ψ⟩ = ⟨β_e sin ψ⟩ = 0 (Wu &
  Sinha 1994's moment trim, β_c = β_s = 0, with the lag harmonics kept).

N is doubled (2N + 1) until the residual of the equations of motion, evaluated on a
grid 4× finer than the nodes and at incommensurate azimuths, is ≤ :data:`ORBIT_TOL`
everywhere; the orbit's harmonics decay geometrically, so a few doublings suffice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rotorstab.errors import ConvergenceError
from rotorstab.floquet import single_threaded_blas
from rotorstab.model.aerodynamics import pitch, residual, thrust_integral
from rotorstab.model.options import coupled_pitch
from rotorstab.model.parameters import LIFT_SLOPE, RotorParameters

__all__ = ["ORBIT_TOL", "Orbit", "orbit_residual", "orbit_trim"]

TWO_PI = 2.0 * math.pi
#: Required max |R| of the equations of motion at every azimuth (and of the side
#: conditions) for a periodic trim orbit.
ORBIT_TOL = 1e-10
#: Newton stops at this max |residual| on the nodes (well below ORBIT_TOL).
_NEWTON_TOL = 1e-13
#: Nodes of the first Newton solve: hover orbits are constant (few suffice); in forward
#: flight 33 nodes (harmonics ≤ 16) usually meet ORBIT_TOL at once up to μ ≈ 0.6.
_START_NODES = 9
_START_NODES_FORWARD = 33
_MAX_NODES = 513
_MAX_ITER = 40
_CHECK_PSI = TWO_PI * np.array([0.1234567, 0.5772157, 0.8660254])


@dataclass(frozen=True)
class Orbit:
    """A 2π-periodic blade motion q(ψ) = (β, ζ) as a finite Fourier series.

    Attributes
    ----------
    cos, sin : ndarray, shape (H + 1, 2)
        q(ψ) = Σ_k cos[k] cos kψ + sin[k] sin kψ (sin[0] = 0), columns (β, ζ) in rad.
    """

    cos: NDArray[np.float64]
    sin: NDArray[np.float64]

    @classmethod
    def from_nodes(cls, values: NDArray[np.float64]) -> Orbit:
        """The trigonometric interpolant of values at N (odd) uniform nodes, shape (N, 2)."""
        num = values.shape[0]
        spec = np.fft.rfft(values, axis=0) / num
        cos = 2.0 * spec.real
        sin = -2.0 * spec.imag
        cos[0], sin[0] = spec.real[0], 0.0
        return cls(cos, sin)

    @property
    def harmonics(self) -> int:
        """H, the highest harmonic held."""
        return self.cos.shape[0] - 1

    @property
    def mean(self) -> tuple[float, float]:
        """(⟨β⟩, ⟨ζ⟩) in rad."""
        return float(self.cos[0, 0]), float(self.cos[0, 1])

    def states(self, psi: ArrayLike) -> tuple[tuple, tuple, tuple]:
        """(β, ζ), (β', ζ'), (β'', ζ'') at azimuths ψ (each of the shape of ψ)."""
        psi = np.asarray(psi, dtype=float)
        k = np.arange(self.harmonics + 1)
        phase = np.multiply.outer(psi, k)
        c, s = np.cos(phase), np.sin(phase)
        q = c @ self.cos + s @ self.sin
        dq = (s @ (-k[:, None] * self.cos)) + c @ (k[:, None] * self.sin)
        ddq = -(c @ (k[:, None] ** 2 * self.cos) + s @ (k[:, None] ** 2 * self.sin))
        return (q[..., 0], q[..., 1]), (dq[..., 0], dq[..., 1]), (ddq[..., 0], ddq[..., 1])


def _differentiation(num: int) -> NDArray[np.float64]:
    """Spectral first-derivative matrix of the N-node (odd N) periodic interpolant."""
    j = np.arange(num)
    diff = j[:, None] - j[None, :]
    with np.errstate(divide="ignore"):
        d = 0.5 * (-1.0) ** diff / np.sin(diff * math.pi / num)
    d[diff == 0] = 0.0
    return d


def _controls(params: RotorParameters, extra: NDArray, kind: str):
    """(θ₀, θ₁c, θ₁s, λ) from the extra unknowns (shape (..., E)) of a trim kind."""
    if kind == "fixed":
        return params.theta0, params.theta1c, params.theta1s, -extra[..., 0:1]
    return extra[..., 0:1], extra[..., 1:2], extra[..., 2:3], _moment_inflow(params)


def _moment_inflow(params: RotorParameters) -> float:
    from rotorstab.model.trim import inflow_ratio

    return float(inflow_ratio(params))


def _equations(
    x: NDArray, params: RotorParameters, kind: str, psi: NDArray, d1: NDArray
) -> NDArray:
    """Collocation residuals at unknowns x, shape (..., 2N + E) → (..., 2N + E)."""
    num = psi.size
    beta, zeta = x[..., :num], x[..., num : 2 * num]
    # One dtype for both operands: numpy's complex-by-real matmul bypasses BLAS (200×).
    d1t = d1.T.astype(x.dtype)
    dbeta, dzeta = beta @ d1t, zeta @ d1t
    ddbeta, ddzeta = dbeta @ d1t, dzeta @ d1t
    th0, th1c, th1s, inflow = _controls(params, x[..., 2 * num :], kind)
    theta_c = pitch(psi, th0, th1c, th1s)
    r_beta, r_zeta = residual(
        params, (beta, zeta), (dbeta, dzeta), (ddbeta, ddzeta), psi, theta_c, inflow
    )
    theta = coupled_pitch(params, theta_c, beta, zeta)
    thrust = thrust_integral(params, beta, zeta, psi, theta, inflow, dbeta, dzeta).mean(
        axis=-1, keepdims=True
    )
    if kind == "fixed":
        lam_i = x[..., 2 * num :]
        ct = params.sigma * thrust
        side = [2.0 * lam_i * np.sqrt(params.mu**2 + lam_i * lam_i) - ct]
    else:
        side = [
            thrust - params.ct_sigma,
            (beta * np.cos(psi)).mean(axis=-1, keepdims=True),
            (beta * np.sin(psi)).mean(axis=-1, keepdims=True),
        ]
    return np.concatenate([r_beta, r_zeta, *side], axis=-1)


def _newton(x: NDArray, params: RotorParameters, kind: str, num: int) -> tuple[NDArray, float, int]:
    from rotorstab.model.trim import complex_step_newton

    psi = TWO_PI * np.arange(num) / num
    d1 = _differentiation(num)
    return complex_step_newton(
        lambda probes: _equations(probes, params, kind, psi, d1), x, _NEWTON_TOL, _MAX_ITER,
        floor=True,
    )  # fmt: skip


def orbit_residual(
    params: RotorParameters, orbit: Orbit, controls: tuple[float, float, float], inflow: float,
    psi: ArrayLike,
) -> NDArray[np.float64]:  # fmt: skip
    """R_β, R_ζ along an orbit at azimuths ψ, shape (2, N)."""
    psi = np.asarray(psi, dtype=float)
    q, dq, ddq = orbit.states(psi)
    theta_c = pitch(psi, *controls)
    return np.array(residual(params, q, dq, ddq, psi, theta_c, inflow))


def _first_guess(params: RotorParameters, kind: str, num: int) -> NDArray:
    from rotorstab.model.trim import _newton as moment_newton

    if kind == "moment-periodic":
        moment = moment_newton(params, 1e-12, 30)
        beta, zeta = moment.beta0, moment.zeta0
        extra = [moment.theta0, moment.theta1c, moment.theta1s]
    else:
        # Hover momentum theory and blade-element thrust at the given collective:
        # C_T/σ ≈ (a/2)(θ₀/3 − λ_i/2), iterated with λ_i = C_T/(2√(μ² + λ_i²)).
        lam_i = 0.05
        for _ in range(50):
            ct = max(params.sigma * 0.5 * LIFT_SLOPE * (params.theta0 / 3.0 - 0.5 * lam_i), 1e-6)
            lam_i = 0.5 * (lam_i + ct / (2.0 * math.sqrt(params.mu**2 + lam_i**2)))
        beta = params.gamma / 8.0 * (params.theta0 - 4.0 * lam_i / 3.0) / params.p**2
        zeta, extra = 0.0, [lam_i]
    return np.concatenate([np.full(num, beta), np.full(num, zeta), extra])


def _refine(x: NDArray, num: int, new: int, extras: int) -> NDArray:
    """Interpolate the node values of x onto a finer odd grid of ``new`` nodes."""
    orbit = Orbit.from_nodes(np.stack([x[:num], x[num : 2 * num]], axis=1))
    psi = TWO_PI * np.arange(new) / new
    (beta, zeta), _, _ = orbit.states(psi)
    return np.concatenate([beta, zeta, x[2 * num : 2 * num + extras]])


def orbit_trim(params: RotorParameters):
    """The periodic trim orbit of a point with ``trim`` ``fixed`` or ``moment-periodic``.

    Returns
    -------
    TrimState
        Controls, the orbit's means β₀, ζ₀, λ, ``residual`` (max |R| on the check grid
        and of the side conditions), ``orbit``, ``ct_sigma`` (the thrust produced)
        and ``validity``.

    Raises
    ------
    ConvergenceError
        When no orbit with residual ≤ ORBIT_TOL is found; the message says why.
    """
    # Small dense products: one BLAS thread (more only synchronise, badly on a busy host).
    with single_threaded_blas():
        return _orbit_trim(params)


def _orbit_trim(params: RotorParameters):
    from rotorstab.model.trim import TrimState, angle_reasons

    kind = params.trim
    extras = 1 if kind == "fixed" else 3
    num = _START_NODES if params.mu == 0.0 else _START_NODES_FORWARD
    x = _first_guess(params, kind, num)
    total = 0
    last = math.inf
    while True:
        x, node_norm, iterations = _newton(x, params, kind, num)
        if iterations < 0 or not np.all(np.isfinite(x)):
            raise ConvergenceError(
                f"no periodic trim orbit ({kind}): Newton did not converge with {num} "
                f"azimuth nodes (residual {node_norm:.3g})"
            )
        total += iterations
        orbit = Orbit.from_nodes(np.stack([x[:num], x[num : 2 * num]], axis=1))
        th0, th1c, th1s, inflow = _controls(params, x[2 * num :], kind)
        controls = (float(np.squeeze(th0)), float(np.squeeze(th1c)), float(np.squeeze(th1s)))
        inflow = float(np.squeeze(inflow))
        check = np.concatenate([TWO_PI * np.arange(4 * num) / (4 * num), _CHECK_PSI])
        error = float(np.max(np.abs(orbit_residual(params, orbit, controls, inflow, check))))
        error = max(error, node_norm)
        if error <= 0.1 * ORBIT_TOL or num >= _MAX_NODES or (error <= ORBIT_TOL and error >= last):
            break
        last = error
        x = _refine(x, num, 2 * num + 1, extras)
        num = 2 * num + 1
    if not error <= ORBIT_TOL:
        raise ConvergenceError(
            f"no periodic trim orbit ({kind}) with residual <= {ORBIT_TOL:g} at every "
            f"azimuth: {error:.3g} with {num} nodes"
        )
    # Thrust produced, and the extreme angles for the validity check, on a fine grid.
    fine = TWO_PI * np.arange(8 * num) / (8 * num)
    (beta, zeta), (dbeta, dzeta), _ = orbit.states(fine)
    theta = coupled_pitch(params, pitch(fine, *controls), beta, zeta)
    thrust = float(np.mean(thrust_integral(params, beta, zeta, fine, theta, inflow, dbeta, dzeta)))
    beta0, zeta0 = orbit.mean
    validity = angle_reasons(
        float(np.max(np.abs(beta))), float(np.max(np.abs(zeta))), float(np.max(np.abs(theta)))
    )
    return TrimState(
        *controls, beta0=beta0, zeta0=zeta0, inflow=inflow, residual=error, iterations=total,
        orbit=orbit, ct_sigma=thrust, validity=validity,
    )  # fmt: skip
