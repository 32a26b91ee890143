r"""Three-state dynamic inflow of Pitt & Peters (1981) coupled to b blades (docs/dynamic-inflow.md).

The trim keeps the uniform momentum inflow λ = −λ_i. The perturbations carry three
inflow states ν = (ν₀, ν_s, ν_c), positive downward like λ_i: blade k at azimuth
ψ_k = ψ + 2π(k − 1)/b sees, at span station r,

.. math:: λ_k(r) = λ − [ν₀ + r (ν_s \sin ψ_k + ν_c \cos ψ_k)],

which enters the kinematics wherever λ does (U_T, U_P stay linear in r, so the span
integrals of :mod:`rotorstab.model.aerodynamics` stay exact: the r-part goes into the
``inflow_slope`` of :func:`~rotorstab.model.aerodynamics.velocity_coefficients`). The
loads that drive the inflow are f = (C_T, C_s, C_c),

.. math::
    C_T = \frac{σ a}{2b} \sum_k \int_0^1 F_{z,k}\,dr, \quad
    C_s = \frac{σ a}{2b} \sum_k \int_0^1 r F_{z,k} \sin ψ_k\,dr, \quad
    C_c = \frac{σ a}{2b} \sum_k \int_0^1 r F_{z,k} \cos ψ_k\,dr,

and the inflow equations are :math:`M_ν ν' + L^{-1} ν = f − f_{trim}` with the apparent
mass :data:`APPARENT_MASS` and the gain matrix :func:`gain_matrix` (wake skew χ).

The perturbation system is the exact Jacobian (complex step) of the b blade residuals
and these three equations: 4b + 3 first-order states. In multi-blade coordinates (the
blade coordinates q_rot = (L_b(ψ) ⊗ I₂) Q of :mod:`rotorstab.model.multiblade`) the
state is x = (Q, Q', ν); in the rotating frame (``frame="rotating"``, the check) it is
(q_rot, q_rot', ν). Its first-order matrix A(ψ) is returned as an exact Fourier series
(a trigonometric polynomial about a constant trim with a constant mass; a smooth periodic
function, resolved to rounding, along a periodic orbit or with elastic coupling), so
every Floquet method applies; the Chebyshev default takes the state-space route.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rotorstab.errors import ConvergenceError
from rotorstab.floquet.system import PeriodicSystem
from rotorstab.model.aerodynamics import (
    force_integrals,
    pitch,
    residual,
    velocity_coefficients,
)
from rotorstab.model.multiblade import mbc_coordinates, mbc_transform
from rotorstab.model.options import coupled_pitch
from rotorstab.model.parameters import LIFT_SLOPE, RotorParameters
from rotorstab.model.perturbation import exact_series
from rotorstab.model.trim import TrimState, trim

__all__ = [
    "APPARENT_MASS",
    "INFLOW_STATES",
    "gain_matrix",
    "inflow_jacobians",
    "inflow_state_names",
    "inflow_system",
    "wake_skew",
]

TWO_PI = 2.0 * math.pi
_STEP = 1e-30
# Eight complex-step directions: β, ζ, β', ζ', β'', ζ'', λ₀ (uniform part of the inflow),
# λ₁ (its span slope), broadcast against ψ.
_DIRECTIONS = 1j * _STEP * np.eye(8)[:, :, None]

#: Pitt–Peters apparent-mass matrix M_ν = diag(8/(3π), 16/(45π), 16/(45π)).
APPARENT_MASS: NDArray[np.float64] = np.diag(
    [8.0 / (3.0 * math.pi), 16.0 / (45.0 * math.pi), 16.0 / (45.0 * math.pi)]
)
APPARENT_MASS.setflags(write=False)

#: Names of the three inflow states, in the order of the system's last three states.
INFLOW_STATES: tuple[str, ...] = ("nu0", "nus", "nuc")


def wake_skew(mu: float, lambda_i: float) -> float:
    """Wake skew angle χ = atan(μ/λ_i) (rad): 0 in hover, → π/2 in fast flight."""
    return math.atan2(mu, lambda_i)


def gain_matrix(mu: float, lambda_i: float) -> NDArray[np.float64]:
    r"""The Pitt–Peters gain matrix L for the loads f = (C_T, C_s, C_c).

    .. math::
        L = \frac{1}{V}\begin{bmatrix} 1/2 & 0 & −τ \\ 0 & 4/(1 + \cos χ) & 0 \\
            τ & 0 & 4\cos χ/(1 + \cos χ) \end{bmatrix},

    τ = (15π/64) tan(χ/2), V = (μ² + 2λ_i²)/√(μ² + λ_i²), χ = :func:`wake_skew`.

    Parameters
    ----------
    mu : float
        Advance ratio.
    lambda_i : float
        Trim induced inflow λ_i = −λ > 0 (positive down).

    Returns
    -------
    ndarray, shape (3, 3)

    Raises
    ------
    ConvergenceError
        When V vanishes (no inflow and no advance: the wake has no mass flow).
    """
    flow = math.hypot(mu, lambda_i)
    if not lambda_i > 0.0 or flow == 0.0:
        raise ConvergenceError(
            f"Pitt-Peters inflow needs a positive trim inflow lambda_i; got {lambda_i:.6g}"
        )
    v = (mu * mu + 2.0 * lambda_i * lambda_i) / flow
    chi = wake_skew(mu, lambda_i)
    tau = 15.0 * math.pi / 64.0 * math.tan(0.5 * chi)
    c = math.cos(chi)
    return (
        np.array(
            [
                [0.5, 0.0, -tau],
                [0.0, 4.0 / (1.0 + c), 0.0],
                [tau, 0.0, 4.0 * c / (1.0 + c)],
            ]
        )
        / v
    )


def inflow_jacobians(
    params: RotorParameters, trim_state: TrimState, psi: ArrayLike
) -> NDArray[np.float64]:
    """Complex-step Jacobians of one blade's residual and thrust integrals at azimuths ψ.

    Parameters
    ----------
    params : RotorParameters
        The operating point.
    trim_state : TrimState
        The trim linearized about (its orbit, when it has one, at ψ).
    psi : array_like, shape (N,)
        The blade's azimuths (rad).

    Returns
    -------
    ndarray, shape (N, 4, 8)
        Rows (R_β, R_ζ, t₀, t₁) with t_j = (a/2)∫₀¹ r^j F_z dr; columns the derivatives
        by (β, ζ, β', ζ', β'', ζ'', λ₀, λ₁) for the blade inflow λ(r) = λ₀ + λ₁ r.
    """
    psi = np.atleast_1d(np.asarray(psi, dtype=float))
    d = _DIRECTIONS
    theta = pitch(psi, trim_state.theta0, trim_state.theta1c, trim_state.theta1s)
    if trim_state.orbit is None:
        q = (trim_state.beta0 + d[0], trim_state.zeta0 + d[1])
        dq, ddq = (d[2], d[3]), (d[4], d[5])
    else:
        q_e, dq_e, ddq_e = trim_state.orbit.states(psi)
        q = (q_e[0] + d[0], q_e[1] + d[1])
        dq, ddq = (dq_e[0] + d[2], dq_e[1] + d[3]), (ddq_e[0] + d[4], ddq_e[1] + d[5])
    inflow, slope = trim_state.inflow + d[6], d[7]
    r_beta, r_zeta = residual(params, q, dq, ddq, psi, theta, inflow, inflow_slope=slope)
    # The loads see the same instantaneous (coupled) pitch as the moments.
    theta_c = coupled_pitch(params, theta, q[0], q[1])
    coeffs = velocity_coefficients(params.hinge, *q, *dq, psi, params.mu, inflow, slope)
    t0, _ = force_integrals(0, theta_c, params.drag_ratio, coeffs)
    t1, _ = force_integrals(1, theta_c, params.drag_ratio, coeffs)
    half_a = 0.5 * LIFT_SLOPE
    rows = np.broadcast_arrays(r_beta, r_zeta, half_a * t0, half_a * t1)
    # jac[n, i, j] = ∂row_i/∂x_j at psi[n].
    return np.stack([r.imag for r in rows], axis=0).transpose(2, 0, 1) / _STEP


def inflow_state_names(blades: int, frame: str = "nonrotating") -> list[str]:
    """Names of the 4b + 3 first-order states of :func:`inflow_system`, in order.

    >>> inflow_state_names(1)
    ['beta0', 'zeta0', "beta0'", "zeta0'", 'nu0', 'nus', 'nuc']
    """
    if frame == "rotating":
        dofs = [f"{dof}{k}" for k in range(1, blades + 1) for dof in ("beta", "zeta")]
    else:
        dofs = mbc_coordinates(blades)
    return dofs + [f"{name}'" for name in dofs] + list(INFLOW_STATES)


def _block_diagonal(blocks: NDArray[np.float64]) -> NDArray[np.float64]:
    """(N, b, 2, 2) blade blocks → (N, 2b, 2b) block-diagonal matrices."""
    n, b = blocks.shape[:2]
    out = np.zeros((n, b, 2, b, 2))
    idx = np.arange(b)
    out[:, idx, :, idx, :] = blocks.transpose(1, 0, 2, 3)
    return out.reshape(n, 2 * b, 2 * b)


def _kron_i2(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """X ⊗ I₂ for a stack X of shape (N, b, b) → (N, 2b, 2b)."""
    n, b, _ = x.shape
    out = np.zeros((n, b, 2, b, 2))
    out[:, :, 0, :, 0] = x
    out[:, :, 1, :, 1] = x
    return out.reshape(n, 2 * b, 2 * b)


def _state_matrices(
    params: RotorParameters,
    trim_state: TrimState,
    psi: NDArray[np.float64],
    frame: str,
    apparent_mass: NDArray[np.float64],
    gain_inverse: NDArray[np.float64],
) -> NDArray[np.float64]:
    """A(ψ) of the coupled blades-plus-inflow system at azimuths ψ, shape (N, 4b+3, 4b+3)."""
    b, num = params.blades, psi.size
    psi_k = psi[:, None] + TWO_PI * np.arange(b) / b  # (N, b)
    jac = inflow_jacobians(params, trim_state, psi_k.ravel()).reshape(num, b, 4, 8)
    s_k, c_k = np.sin(psi_k)[..., None], np.cos(psi_k)[..., None]  # (N, b, 1)
    # Rotating frame, blade by blade: M q'' + C q' + K q + G ν = 0 and
    # M_ν ν' + L⁻¹ ν = D q + E q' + H ν.
    m_rot = _block_diagonal(jac[:, :, 0:2, 4:6])
    c_rot = _block_diagonal(jac[:, :, 0:2, 2:4])
    k_rot = _block_diagonal(jac[:, :, 0:2, 0:2])
    # ∂λ_k/∂ν = −(1, r sin ψ_k, r cos ψ_k): the r goes with the slope λ₁.
    d_lam0, d_lam1 = jac[:, :, :, 6], jac[:, :, :, 7]  # (N, b, 4)
    by_nu = -np.stack([d_lam0, d_lam1 * s_k, d_lam1 * c_k], axis=-1)  # (N, b, 4, 3)
    g_rot = by_nu[:, :, 0:2, :].reshape(num, 2 * b, 3)
    # Loads per blade (σ/b)(t₀, t₁ sin ψ_k, t₁ cos ψ_k): rows of ∂/∂(q, q', ν).
    scale = params.sigma / b
    weights = np.stack([np.ones_like(psi_k), np.sin(psi_k), np.cos(psi_k)], axis=-1)
    rows_t = np.stack([jac[:, :, 2, :], jac[:, :, 3, :], jac[:, :, 3, :]], axis=2)  # (N,b,3,8)
    load = scale * weights[..., None] * rows_t  # (N, b, 3, 8)
    d_rot = load[..., 0:2].transpose(0, 2, 1, 3).reshape(num, 3, 2 * b)
    e_rot = load[..., 2:4].transpose(0, 2, 1, 3).reshape(num, 3, 2 * b)
    load_nu = (
        scale
        * weights[..., None]
        * np.stack([by_nu[:, :, 2, :], by_nu[:, :, 3, :], by_nu[:, :, 3, :]], axis=2)
    )  # (N, b, 3, 3)
    h = load_nu.sum(axis=1)

    if frame == "rotating":
        eye = np.broadcast_to(np.eye(2 * b), (num, 2 * b, 2 * b))
        t, dt, ddt, tinv = eye, np.zeros_like(eye), np.zeros_like(eye), eye
    else:
        lmat, dl, ddl, linv = mbc_transform(psi, b)
        t, dt, ddt, tinv = (_kron_i2(x) for x in (lmat, dl, ddl, linv))
    m_nr = tinv @ m_rot @ t
    c_nr = tinv @ (2.0 * m_rot @ dt + c_rot @ t)
    k_nr = tinv @ (m_rot @ ddt + c_rot @ dt + k_rot @ t)
    g_nr = tinv @ g_rot
    d_nr = d_rot @ t + e_rot @ dt
    e_nr = e_rot @ t

    n = 2 * b
    a = np.zeros((num, 2 * n + 3, 2 * n + 3))
    a[:, :n, n : 2 * n] = np.eye(n)
    a[:, n : 2 * n, :] = -np.linalg.solve(m_nr, np.concatenate([k_nr, c_nr, g_nr], axis=2))
    mnu_inv = np.linalg.inv(apparent_mass)
    a[:, 2 * n :, :n] = mnu_inv @ d_nr
    a[:, 2 * n :, n : 2 * n] = mnu_inv @ e_nr
    a[:, 2 * n :, 2 * n :] = mnu_inv @ (h - gain_inverse)
    return a


def inflow_system(
    params: RotorParameters,
    trim_state: TrimState | None = None,
    *,
    frame: str = "nonrotating",
    apparent_mass: ArrayLike | None = None,
) -> PeriodicSystem:
    """The perturbation system of b blades coupled by Pitt–Peters dynamic inflow.

    Parameters
    ----------
    params : RotorParameters
        The operating point; ``blades`` = b ≥ 1 (``inflow`` is not read: this is the
        coupled system whatever it says).
    trim_state : TrimState, optional
        Computed by :func:`~rotorstab.model.trim.trim` when omitted.
    frame : {"nonrotating", "rotating"}
        Multi-blade coordinates (the default; b = 1, 2 have a constant transform) or
        the blades' own rotating coordinates (the check: similar multipliers).
    apparent_mass : array_like (3, 3), optional
        M_ν; :data:`APPARENT_MASS` by default (other values for the quasi-steady
        limit M_ν → 0).

    Returns
    -------
    PeriodicSystem
        First order, 4b + 3 states, period 2π: (Q, Q', ν) with Q in the order of
        :func:`~rotorstab.model.multiblade.mbc_coordinates` (rotating frame:
        (β₁, ζ₁, …, β_b, ζ_b) and rates), ν = (ν₀, ν_s, ν_c) last. The attribute
        ``inflow_states`` holds the indices of the three inflow states and
        ``state_names`` the names of all of them (:func:`inflow_state_names`).

    Raises
    ------
    ConvergenceError
        When the trim inflow is not positive (no wake mass flow) or A(ψ) has no
        resolvable Fourier series.
    """
    if frame not in ("nonrotating", "rotating"):
        raise ValueError(f"frame must be 'nonrotating' or 'rotating', got {frame!r}")
    if trim_state is None:
        trim_state = trim(params)
    mass = APPARENT_MASS if apparent_mass is None else np.asarray(apparent_mass, dtype=float)
    gain_inverse = np.linalg.inv(gain_matrix(params.mu, -trim_state.inflow))

    def sample(psi: NDArray[np.float64]) -> NDArray[np.float64]:
        return _state_matrices(params, trim_state, psi, frame, mass, gain_inverse)

    # Degree ≤ blade degree (3 about a constant trim) + 1 (sin ψ_k of the loads and
    # the cyclic inflow) + 2⌊b/2⌋ (the transform on both sides); 64 samples cover b ≤ 5
    # at once, more are added until the spectrum ends.
    start = max(64, 1 << (4 * (4 + 2 * (params.blades // 2)) + 3).bit_length())
    try:
        series = exact_series(sample, start=start)
    except np.linalg.LinAlgError as err:  # a singular exact-inertia mass
        raise ConvergenceError(f"the blade mass matrix is singular: {err}") from err
    system = PeriodicSystem.from_fourier(TWO_PI, A=series)
    b = params.blades
    object.__setattr__(system, "inflow_states", (4 * b, 4 * b + 1, 4 * b + 2))
    object.__setattr__(system, "state_names", tuple(inflow_state_names(b, frame)))
    return system
