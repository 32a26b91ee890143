r"""Kinematics, section forces, aerodynamic moments and equations of motion (docs/model.md).

Every function is numpy-vectorized: its array arguments broadcast against each other
(typically a grid of azimuths ψ against a stack of states), and every operation is
analytic, so complex arguments give exact complex-step derivatives.

Both velocity components are linear in the span station r,

.. math:: U_T = a_T r + b_T, \qquad U_P = a_P r + b_P,

so the span integrals of the (quadratic) section forces weighted by r^k are done in
closed form, exactly:
:math:`\int_0^1 r^k U_X U_Y\,dr = a_X a_Y/(k+3) + (a_X b_Y + b_X a_Y)/(k+2) + b_X b_Y/(k+1)`.

The ``params`` arguments are duck-typed: anything with the attributes of
:class:`~rotorstab.model.parameters.RotorParameters` used here (``hinge``, ``mu``,
``gamma``, ``p``, ``omega_zeta``, ``zeta_beta``, ``zeta_zeta``, ``drag_ratio``; the
options ``precone``, ``kp_beta``, ``kp_zeta``, ``elastic_coupling``, ``inertia`` are
read with their defaults when absent). The options' terms (docs/model-options.md) live
in :mod:`rotorstab.model.options`; with every option off the residual is evaluated by
the baseline's own expressions, so its numbers are the baseline's to the bit.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rotorstab.model.options import coupled_pitch, inertia_and_springs
from rotorstab.model.parameters import LIFT_SLOPE

__all__ = [
    "aerodynamic_moments",
    "coupled_pitch",
    "force_integrals",
    "moments_and_thrust",
    "pitch",
    "residual",
    "thrust_integral",
    "velocity_coefficients",
]

Array = NDArray[Any]


def pitch(psi: ArrayLike, theta0: ArrayLike, theta1c: ArrayLike, theta1s: ArrayLike) -> Array:
    """Blade pitch θ(ψ) = θ₀ + θ₁c cos ψ + θ₁s sin ψ (rad)."""
    psi = np.asarray(psi)
    return theta0 + theta1c * np.cos(psi) + theta1s * np.sin(psi)


def velocity_coefficients(
    hinge: str,
    beta: ArrayLike,
    zeta: ArrayLike,
    dbeta: ArrayLike,
    dzeta: ArrayLike,
    psi: ArrayLike,
    mu: ArrayLike,
    inflow: ArrayLike,
    inflow_slope: ArrayLike | None = None,
) -> tuple[Array, Array, Array, Array]:
    """Span-linear coefficients of the tangential and normal velocities.

    Kaza & Kvaternik (1979) eqs. 21b, 21c (flap-lag) and 22b, 22c (lag-flap), divided by ΩR.

    Parameters
    ----------
    hinge : {"flap-lag", "lag-flap"}
        Hinge sequence.
    beta, zeta : array_like
        Flap and lag angles (rad), broadcastable.
    dbeta, dzeta : array_like
        Their azimuth rates β', ζ' (rad/rad).
    psi : array_like
        Azimuth ψ (rad).
    mu : array_like
        Advance ratio.
    inflow : array_like
        Inflow ratio λ (positive up; negative in normal thrusting flight).
    inflow_slope : array_like, optional
        λ₁ of a span-linear inflow λ(r) = λ + λ₁ r (the Pitt–Peters cyclic states,
        :mod:`rotorstab.model.inflow`); None (the baseline) for a uniform one.

    Returns
    -------
    a_T, b_T, a_P, b_P : ndarray
        U_T = a_T r + b_T and U_P = a_P r + b_P, broadcast shape of the inputs.
    """
    cb, sb = np.cos(beta), np.sin(beta)
    cz, sz = np.cos(zeta), np.sin(zeta)
    cp, sp = np.cos(psi), np.sin(psi)
    if hinge == "flap-lag":
        a_t = dzeta + cb
        b_t = mu * cp * cb * sz + mu * sp * cz + inflow * sb * sz
        a_p = dbeta * cz + sb * sz
        b_p = mu * cp * sb - inflow * cb
    elif hinge == "lag-flap":
        a_t = (dzeta + 1.0) * cb
        b_t = mu * (cp * sz + sp * cz)
        a_p = dbeta + 0.0 * cb
        b_p = mu * cp * sb * cz - inflow * cb - mu * sp * sb * sz
    else:  # RotorParameters validates; this guards direct callers
        raise ValueError(f"unknown hinge sequence {hinge!r}")
    if inflow_slope is not None:  # λ enters b_T, b_P linearly, so λ₁ r enters a_T, a_P
        if hinge == "flap-lag":
            a_t = a_t + inflow_slope * sb * sz
        a_p = a_p - inflow_slope * cb
    return a_t, b_t, a_p, b_p


def _span_products(a1: Array, b1: Array, a2: Array, b2: Array) -> tuple[Array, Array, Array]:
    """The coefficients (r², r, 1) of (a1 r + b1)(a2 r + b2)."""
    return a1 * a2, a1 * b2 + b1 * a2, b1 * b2


def _span(k: int, products: tuple[Array, Array, Array]) -> Array:
    """∫₀¹ r^k (a1 r + b1)(a2 r + b2) dr, exact, from :func:`_span_products`."""
    c2, c1, c0 = products
    return c2 / (k + 3) + c1 / (k + 2) + c0 / (k + 1)


def _force_products(coefficients: tuple[Array, Array, Array, Array]) -> tuple[tuple, tuple, tuple]:
    """The span products of U_T², U_T U_P and U_P², shared by every weight r^k."""
    a_t, b_t, a_p, b_p = coefficients
    return (
        _span_products(a_t, b_t, a_t, b_t),
        _span_products(a_t, b_t, a_p, b_p),
        _span_products(a_p, b_p, a_p, b_p),
    )


def force_integrals(
    k: int,
    theta: ArrayLike,
    drag_ratio: ArrayLike,
    coefficients: tuple[Array, Array, Array, Array],
) -> tuple[Array, Array]:
    """Span integrals ∫₀¹ r^k F_z dr and ∫₀¹ r^k F_y dr of the section forces.

    F_z = U_T(θ U_T − U_P) + d U_T U_P and F_y = −[U_P(θ U_T − U_P) + d U_T²], per unit
    span and divided by ½ρac(ΩR)² (docs/model.md, "Aerodynamics").

    Parameters
    ----------
    k : int
        Power of r in the weight (0 for the thrust, 1 for the hinge moments).
    theta : array_like
        Pitch θ at each azimuth (rad).
    drag_ratio : array_like
        d = C_d0 / a.
    coefficients : tuple of ndarray
        (a_T, b_T, a_P, b_P) from :func:`velocity_coefficients`.

    Returns
    -------
    fz, fy : ndarray
        The two integrals, broadcast shape.
    """
    tt, tp, pp = (_span(k, x) for x in _force_products(coefficients))
    fz = theta * tt - (1.0 - drag_ratio) * tp
    fy = pp - theta * tp - drag_ratio * tt
    return fz, fy


def aerodynamic_moments(
    params: Any,
    beta: ArrayLike,
    zeta: ArrayLike,
    dbeta: ArrayLike,
    dzeta: ArrayLike,
    psi: ArrayLike,
    theta: ArrayLike,
    inflow: ArrayLike,
    inflow_slope: ArrayLike | None = None,
) -> tuple[Array, Array]:
    """Flap and lag aerodynamic moments M_β, M_ζ about the hinges, divided by IΩ².

    Kaza & Kvaternik (1979) eqs. 29 (flap-lag: M_β = (γ/2)∫ r cos ζ F_z, M_ζ = (γ/2)∫ r F_y) and 30
    (lag-flap: M_β = (γ/2)∫ r F_z, M_ζ = (γ/2)∫ r cos β F_y).

    Parameters
    ----------
    params : RotorParameters or compatible
        Uses ``hinge``, ``mu``, ``gamma`` and ``drag_ratio``.
    beta, zeta, dbeta, dzeta, psi, theta : array_like
        Flap, lag, their rates, azimuth and pitch (rad), broadcastable.
    inflow : array_like
        Inflow ratio λ.
    inflow_slope : array_like, optional
        Span slope λ₁ of the inflow, λ(r) = λ + λ₁ r (see :func:`velocity_coefficients`).

    Returns
    -------
    M_beta, M_zeta : ndarray
        Broadcast shape of the inputs.
    """
    coeffs = velocity_coefficients(
        params.hinge, beta, zeta, dbeta, dzeta, psi, params.mu, inflow, inflow_slope
    )
    fz, fy = force_integrals(1, theta, params.drag_ratio, coeffs)
    return _hinge_moments(params, beta, zeta, fz, fy)


def _hinge_moments(params: Any, beta: ArrayLike, zeta: ArrayLike, fz: Array, fy: Array):
    half_gamma = 0.5 * params.gamma
    if params.hinge == "flap-lag":
        return half_gamma * np.cos(zeta) * fz, half_gamma * fy
    return half_gamma * fz, half_gamma * np.cos(beta) * fy


def thrust_integral(
    params: Any,
    beta: ArrayLike,
    zeta: ArrayLike,
    psi: ArrayLike,
    theta: ArrayLike,
    inflow: ArrayLike,
    dbeta: ArrayLike = 0.0,
    dzeta: ArrayLike = 0.0,
) -> Array:
    """Instantaneous blade thrust (a/2) ∫₀¹ F_z dr; its ψ-average is C_T/σ.

    ``theta`` is the blade's instantaneous pitch; the rates default to zero (a
    constant trim state), a periodic orbit gives its own.
    """
    coeffs = velocity_coefficients(params.hinge, beta, zeta, dbeta, dzeta, psi, params.mu, inflow)
    fz, _ = force_integrals(0, theta, params.drag_ratio, coeffs)
    return 0.5 * LIFT_SLOPE * fz


def moments_and_thrust(
    params: Any,
    beta: ArrayLike,
    zeta: ArrayLike,
    psi: ArrayLike,
    theta: ArrayLike,
    inflow: ArrayLike,
) -> tuple[Array, Array, Array]:
    """M_β, M_ζ and the thrust integrand of a constant state (zero rates), together.

    The numbers of ``aerodynamic_moments(params, beta, zeta, 0, 0, psi, theta, inflow)``
    and ``thrust_integral(params, beta, zeta, psi, theta, inflow)`` to the bit, with
    the kinematics and the span products computed once for both (the trim equations
    need all three at every Newton step).
    """  # fmt: skip
    coeffs = velocity_coefficients(params.hinge, beta, zeta, 0.0, 0.0, psi, params.mu, inflow)
    tt, tp, pp = _force_products(coeffs)
    d = params.drag_ratio
    tt1, tp1 = _span(1, tt), _span(1, tp)
    fz = theta * tt1 - (1.0 - d) * tp1
    fy = _span(1, pp) - theta * tp1 - d * tt1
    thrust = 0.5 * LIFT_SLOPE * (theta * _span(0, tt) - (1.0 - d) * _span(0, tp))
    return (*_hinge_moments(params, beta, zeta, fz, fy), thrust)


def residual(
    params: Any,
    q: tuple[ArrayLike, ArrayLike],
    dq: tuple[ArrayLike, ArrayLike],
    ddq: tuple[ArrayLike, ArrayLike],
    psi: ArrayLike,
    theta: ArrayLike,
    inflow: ArrayLike,
    inflow_slope: ArrayLike | None = None,
) -> tuple[Array, Array]:
    r"""Residual R(q, q', q'', ψ) of the equations of motion (docs/model.md, docs/model-options.md).

    Baseline (Kaza & Kvaternik 1979, eq. 13):

    .. math::
        R_β = β'' + 2ζ_β p β' + p^2 β + 2 β ζ' − M_β, \qquad
        R_ζ = ζ'' + 2ζ_ζ ω_ζ ζ' + ω_ζ^2 ζ − 2 β β' − M_ζ

    General form with the options: R_β = I_β + 2ζ_β p β' + S_β − M_β,
    R_ζ = I_ζ + 2ζ_ζ ω_ζ ζ' + S_ζ − M_ζ, the pitch coupled to the instantaneous
    angles, θ − K_Pβ β − K_Pζ ζ (see :mod:`rotorstab.model.options`).

    Parameters
    ----------
    params : RotorParameters or compatible
        The operating point.
    q, dq, ddq : pair of array_like
        (β, ζ), (β', ζ'), (β'', ζ''), each broadcastable with ``psi``.
    psi : array_like
        Azimuth (rad).
    theta : array_like
        Control pitch θ₀ + θ₁c cos ψ + θ₁s sin ψ at ``psi`` (rad); the kinematic
        couplings are added here, from ``q``.
    inflow : array_like
        Inflow ratio λ.
    inflow_slope : array_like, optional
        Span slope λ₁ of the inflow, λ(r) = λ + λ₁ r (dynamic inflow); None: uniform.

    Returns
    -------
    R_beta, R_zeta : ndarray
        Broadcast shape of the inputs.
    """
    beta, zeta = q
    dbeta, dzeta = dq
    ddbeta, ddzeta = ddq
    theta = coupled_pitch(params, theta, beta, zeta)
    m_beta, m_zeta = aerodynamic_moments(
        params, beta, zeta, dbeta, dzeta, psi, theta, inflow, inflow_slope
    )
    p, wz = params.p, params.omega_zeta
    general = inertia_and_springs(params, q, dq, ddq, theta)
    if general is not None:
        i_beta, i_zeta = general
        r_beta = i_beta + 2.0 * params.zeta_beta * p * dbeta
        r_zeta = i_zeta + 2.0 * params.zeta_zeta * wz * dzeta
        return r_beta - m_beta, r_zeta - m_zeta
    r_beta = ddbeta + 2.0 * params.zeta_beta * p * dbeta + p * p * beta + 2.0 * beta * dzeta
    r_zeta = ddzeta + 2.0 * params.zeta_zeta * wz * dzeta + wz * wz * zeta - 2.0 * beta * dbeta
    return r_beta - m_beta, r_zeta - m_zeta
