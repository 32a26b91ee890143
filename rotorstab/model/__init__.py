"""The rotor model: parameters, trim, perturbation matrices, multi-blade transform.

The physics is ``docs/model.md`` (the baseline model of Kaza & Kvaternik 1979):
an isolated, centrally hinged, spring-restrained rigid blade with flap β and lag ζ,
quasi-steady strip aerodynamics, uniform momentum inflow and a moment trim; and its
options (precone, pitch-flap and pitch-lag coupling, elastic coupling, exact inertia,
periodic-orbit trims: :mod:`rotorstab.model.options`, :mod:`rotorstab.model.orbit`).

Typical use::

    params = RotorParameters(mu=0.3, blades=4)
    system = build_system(params)          # a PeriodicSystem for rotorstab.floquet
"""

from __future__ import annotations

import numpy as np

from rotorstab.errors import ConfigError
from rotorstab.floquet.system import PeriodicSystem
from rotorstab.model.inflow import inflow_system
from rotorstab.model.modes import RotorModes, rotor_modes
from rotorstab.model.multiblade import mbc_coordinates, mbc_system
from rotorstab.model.parameters import (
    CONTROLS,
    LIFT_SLOPE,
    PARAMETERS,
    ParameterSpec,
    RotorParameters,
    context_for,
)
from rotorstab.model.perturbation import blade_matrices, blade_system
from rotorstab.model.trim import TrimState, inflow_ratio, trim

__all__ = [
    "CONTROLS",
    "LIFT_SLOPE",
    "PARAMETERS",
    "ParameterSpec",
    "RotorModes",
    "RotorParameters",
    "TrimState",
    "blade_matrices",
    "blade_system",
    "build_system",
    "context_for",
    "inflow_ratio",
    "inflow_system",
    "mbc_coordinates",
    "mbc_system",
    "rotor_modes",
    "trim",
]


def build_system(
    params: RotorParameters, trim_state: TrimState | None = None, *, full_mbc: bool = True
) -> PeriodicSystem:
    """The perturbation system whose Floquet exponents decide the stability of a point.

    Parameters
    ----------
    params : RotorParameters
        The operating point.
    trim_state : TrimState, optional
        Computed by :func:`trim` when omitted.
    full_mbc : bool
        For b ≥ 2: build the 2b-DOF nonrotating multi-blade system (True), or return
        the single-blade system (False). The blades are identical and uncoupled (no
        hub motion, no inflow dynamics), so the multi-blade transition matrix is
        similar to the block-diagonal one of the blades: its multipliers are the
        single blade's, each repeated b times, and the stability verdict and the
        distinct exponents are the same. The MBC system is the physically fixed-frame
        view (and the check that the transformation is right); the blade system is
        b-times smaller and cheaper.

        With ``inflow: pitt-peters`` the blades are coupled through the wake and
        ``full_mbc`` is not read: every b gets the coupled multi-blade system of
        :func:`~rotorstab.model.inflow.inflow_system`.

    Returns
    -------
    PeriodicSystem
        Second order, period 2π (ψ in rad), mass the identity (second-degree inertia;
        with ``inertia="exact"`` the exact M(ψ), periodic along a periodic trim
        orbit). b = 1 (or
        ``full_mbc=False``): n = 2, state (Δβ, Δζ, Δβ', Δζ'). Otherwise n = 2b, state
        (Q, Q') in the order of :func:`mbc_coordinates`. With Pitt–Peters inflow:
        first order, 4b + 3 states (Q, Q', ν₀, ν_s, ν_c).
    """
    if not isinstance(params, RotorParameters):
        raise ConfigError(f"build_system needs a RotorParameters, got {type(params).__name__}")
    if trim_state is not None and not isinstance(trim_state, TrimState):
        raise ConfigError(
            f"trim_state must be a TrimState (from trim()) or None, got {type(trim_state).__name__}"
        )
    if not isinstance(full_mbc, (bool, np.bool_)):
        raise ConfigError(f"full_mbc must be True or False, got {full_mbc!r}")
    if trim_state is None:
        trim_state = trim(params)
    if params.inflow == "pitt-peters":
        return inflow_system(params, trim_state)
    if params.blades == 1 or not full_mbc:
        return blade_system(params, trim_state)
    return mbc_system(params, trim_state)
