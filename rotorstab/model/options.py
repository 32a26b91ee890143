r"""The model options of docs/model-options.md: couplings, springs and inertia.

Pitch with the kinematic couplings (K_Pβ = tan δ₃ > 0: nose down as the blade flaps
up; K_Pζ > 0: nose down as the blade leads), at the instantaneous blade angles:

.. math:: θ = θ_0 + θ_{1c}\cos ψ + θ_{1s}\sin ψ − K_{Pβ} β − K_{Pζ} ζ.

Springs with precone β_pc and the elastic coupling R of Ormiston & Hodges (1972):
hub springs (fraction 1 − R of the flexibility, not pitching) in series with blade
springs (fraction R, pitching with the blade), nonrotating frequencies
ω_β0² = p² − 1 and ω_ζ0² = ω_ζ²:

.. math::
    S_β = K_{ββ}(β − β_{pc}) + K_{βζ} ζ, \qquad S_ζ = K_{βζ}(β − β_{pc}) + K_{ζζ} ζ,

    K_{ββ} = [ω_{β0}^2 + R(ω_{ζ0}^2 − ω_{β0}^2)\sin^2θ]/Δ, \quad
    K_{ζζ} = [ω_{ζ0}^2 − R(ω_{ζ0}^2 − ω_{β0}^2)\sin^2θ]/Δ,

    K_{βζ} = R(ω_{ζ0}^2 − ω_{β0}^2)\sin θ\cos θ/Δ, \quad
    Δ = 1 + R(1 − R)(ω_{ζ0}^2 − ω_{β0}^2)^2\sin^2θ/(ω_{ζ0}^2ω_{β0}^2).

Inertia: ``second-degree`` (Kaza & Kvaternik 1979, eq. 13) I_β = β'' + β + 2βζ',
I_ζ = ζ'' − 2ββ'; ``exact``: Lagrange's equations of the rigid blade's kinetic energy,
flap-lag

.. math::
    I_β = \cos^2ζ\,β'' − 2\sinζ\cosζ\,β'ζ' + 2\sinβ\cos^2ζ\,ζ' + \sinβ\cosβ\cos^2ζ,
    \qquad I_ζ = ζ'' − 2\sinβ\cos^2ζ\,β' + \sinζ\cosζ\,(β'^2 − \sin^2β),

lag-flap (Wu & Sinha 1994, eq. 15)

.. math:: I_β = β'' + \sinβ\cosβ\,(1 + ζ')^2, \qquad
          I_ζ = \cos^2β\,ζ'' − 2\sinβ\cosβ\,β'(1 + ζ').

Every function is vectorized and analytic (complex-step safe); ``params`` is
duck-typed, an option it lacks taking its default, so the batch engine's stacked
parameters (arrays of shape (P, 1, …)) work as well.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "coupled_pitch",
    "inertia_and_springs",
    "inertia_terms",
    "spring_moments",
    "static_terms",
    "uses_elastic_coupling",
]

Array = NDArray[Any]


def _option(params: Any, name: str, default: Any = 0.0) -> Any:
    return getattr(params, name, default)


def _nonzero(value: Any) -> bool:
    return bool(np.any(np.asarray(value) != 0.0))


def uses_elastic_coupling(params: Any) -> bool:
    """Whether the springs depend on the pitch (R ≠ 0 for some point)."""
    return _nonzero(_option(params, "elastic_coupling"))


def coupled_pitch(params: Any, theta: ArrayLike, beta: ArrayLike, zeta: ArrayLike) -> Array:
    """Instantaneous pitch θ − K_Pβ β − K_Pζ ζ (rad); ``theta`` is the control pitch.

    Without couplings ``theta`` is returned unchanged (not even a zero added).
    """
    kp_beta, kp_zeta = _option(params, "kp_beta"), _option(params, "kp_zeta")
    if _nonzero(kp_beta):
        theta = theta - kp_beta * beta
    if _nonzero(kp_zeta):
        theta = theta - kp_zeta * zeta
    return theta


def spring_moments(
    params: Any, beta: ArrayLike, zeta: ArrayLike, theta: ArrayLike
) -> tuple[Array, Array]:
    """Spring moments S_β, S_ζ (divided by IΩ²) at the instantaneous pitch θ (rad)."""
    w_beta2 = params.p * params.p - 1.0
    w_zeta2 = params.omega_zeta * params.omega_zeta
    flap = beta - _option(params, "precone")
    if not uses_elastic_coupling(params):
        return w_beta2 * flap, w_zeta2 * zeta
    r = _option(params, "elastic_coupling")
    s, c = np.sin(theta), np.cos(theta)
    s2 = s * s
    diff = w_zeta2 - w_beta2
    r_diff = r * diff
    # One (complex) division for the three: the real factors are formed first.
    inv_delta = 1.0 / (1.0 + (r * (1.0 - r) * diff * diff / (w_zeta2 * w_beta2)) * s2)
    k_bb = (w_beta2 + r_diff * s2) * inv_delta
    k_zz = (w_zeta2 - r_diff * s2) * inv_delta
    k_bz = r_diff * (s * c) * inv_delta
    return k_bb * flap + k_bz * zeta, k_bz * flap + k_zz * zeta


def inertia_terms(
    params: Any,
    q: tuple[ArrayLike, ArrayLike],
    dq: tuple[ArrayLike, ArrayLike],
    ddq: tuple[ArrayLike, ArrayLike],
) -> tuple[Array, Array]:
    """Inertia terms I_β, I_ζ (divided by IΩ²) of the chosen inertia model and hinge."""
    beta, zeta = q
    dbeta, dzeta = dq
    ddbeta, ddzeta = ddq
    if _option(params, "inertia", "second-degree") == "second-degree":
        return ddbeta + beta + 2.0 * beta * dzeta, ddzeta - 2.0 * beta * dbeta
    sb, cb = np.sin(beta), np.cos(beta)
    if params.hinge == "flap-lag":
        sz, cz = np.sin(zeta), np.cos(zeta)
        cz2 = cz * cz
        i_beta = cz2 * ddbeta - 2.0 * sz * cz * dbeta * dzeta + 2.0 * sb * cz2 * dzeta
        i_beta = i_beta + sb * cb * cz2
        i_zeta = ddzeta - 2.0 * sb * cz2 * dbeta + sz * cz * (dbeta * dbeta - sb * sb)
        return i_beta, i_zeta
    spin = 1.0 + dzeta
    return ddbeta + sb * cb * spin * spin, cb * cb * ddzeta - 2.0 * sb * cb * dbeta * spin


def inertia_and_springs(
    params: Any,
    q: tuple[ArrayLike, ArrayLike],
    dq: tuple[ArrayLike, ArrayLike],
    ddq: tuple[ArrayLike, ArrayLike],
    theta: ArrayLike,
) -> tuple[Array, Array] | None:
    """I + S of the general residual, or None when the baseline's expressions apply.

    None means second-degree inertia, no precone and no elastic coupling: the
    residual then keeps the baseline's p²β + 2βζ', ω_ζ²ζ − 2ββ' (the same numbers to
    the bit as before the options existed).
    """
    if (
        _option(params, "inertia", "second-degree") == "second-degree"
        and not _nonzero(_option(params, "precone"))
        and not uses_elastic_coupling(params)
    ):
        return None
    i_beta, i_zeta = inertia_terms(params, q, dq, ddq)
    s_beta, s_zeta = spring_moments(params, q[0], q[1], theta)
    return i_beta + s_beta, i_zeta + s_zeta


def static_terms(
    params: Any, beta: ArrayLike, zeta: ArrayLike, theta: ArrayLike
) -> tuple[Array, Array] | None:
    """I + S at a constant state (all rates zero), or None for the baseline.

    For the moment trim: the flap equation's centrifugal-plus-spring moment and the
    lag equation's, at constant (β, ζ) and the instantaneous pitch θ (which makes
    them ψ-dependent only with elastic coupling).
    """
    zero = (0.0, 0.0)
    return inertia_and_springs(params, (beta, zeta), zero, zero, theta)
