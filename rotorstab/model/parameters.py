"""Rotor parameters of the baseline flap-lag model (``docs/model.md``, table "Parameters").

Every quantity is nondimensional (lengths by R, velocities by ΩR, time by 1/Ω).
:data:`PARAMETERS` is the one table of keys, kinds, defaults and allowed ranges; the
case-file parser validates and describes keys through it, and :class:`RotorParameters`
validates itself through it on construction.
"""

from __future__ import annotations

import math
import numbers
from collections import OrderedDict
from dataclasses import dataclass, fields
from dataclasses import replace as _dc_replace
from typing import Any, Literal

from rotorstab.errors import ConfigError

__all__ = ["HINGES", "LIFT_SLOPE", "PARAMETERS", "ParameterSpec", "RotorParameters"]

#: Lift-curve slope a of the blade sections, fixed at 2π per radian (docs/model.md).
LIFT_SLOPE: float = 2.0 * math.pi

#: The two hinge sequences: the lag hinge flaps with the blade, or the flap hinge lags.
HINGES: tuple[str, ...] = ("flap-lag", "lag-flap")


@dataclass(frozen=True)
class ParameterSpec:
    """Description and validation rule of one rotor parameter.

    Attributes
    ----------
    key : str
        Name in case files and in :class:`RotorParameters`.
    kind : {"float", "int", "choice"}
        Type of the value.
    default : float, int or str
        The default of docs/model.md (Wu & Sinha's 1994 case set).
    allowed : str
        The allowed range as text, e.g. ``"0 <= mu < 1"``.
    description : str
        One line for help texts.
    unit : str
        Unit of the value ("-" when dimensionless, "per rev" for frequencies).
    low, high : float or None
        Bounds (None: unbounded on that side).
    low_inclusive, high_inclusive : bool
        Whether the bound itself is allowed.
    choices : tuple of str
        The admissible values of a ``"choice"`` parameter.
    """

    key: str
    kind: Literal["float", "int", "choice"]
    default: float | int | str
    allowed: str
    description: str
    unit: str
    low: float | None = None
    high: float | None = None
    low_inclusive: bool = True
    high_inclusive: bool = True
    choices: tuple[str, ...] = ()

    def validate(self, value: Any) -> float | int | str:
        """Check one value and return it normalized (float, int or str).

        Only genuine numbers are accepted for numeric keys: strings such as ``"1e-2"``
        are the case-file parser's job to convert, and booleans are refused although
        Python counts them as integers.

        Raises
        ------
        ConfigError
            Naming the key, the value and the allowed range.
        """
        if self.kind == "choice":
            if not isinstance(value, str) or value not in self.choices:
                raise ConfigError(f"{self.key} = {value!r} is not allowed: {self.allowed}")
            return value
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            what = "an integer" if self.kind == "int" else "a number"
            raise ConfigError(f"{self.key} = {value!r} is not {what}: allowed {self.allowed}")
        if self.kind == "int":
            if not isinstance(value, numbers.Integral):
                raise ConfigError(
                    f"{self.key} = {value!r} is not an integer: allowed {self.allowed}"
                )
            number: float | int = int(value)
        else:
            number = float(value) + 0.0  # + 0.0: -0.0 is 0.0 (one row, one case hash)
            if not math.isfinite(number):
                raise ConfigError(f"{self.key} = {value!r} is not finite: allowed {self.allowed}")
        if not self._in_range(number):
            raise ConfigError(f"{self.key} = {value!r} is out of range: allowed {self.allowed}")
        return number

    def _in_range(self, x: float) -> bool:
        if self.low is not None and (x < self.low or (x == self.low and not self.low_inclusive)):
            return False
        return not (
            self.high is not None
            and (x > self.high or (x == self.high and not self.high_inclusive))
        )


def _float(key: str, default: float, allowed: str, description: str, unit: str = "-", **kw: Any):
    return ParameterSpec(key, "float", default, allowed, description, unit, **kw)


#: Upper bounds of the frequencies (per rev) and damping ratios. Far beyond any rotor
#: (hingeless blades have p ≈ 1.1–1.2, ω_ζ ≈ 0.3–1.6; structural damping is a few per
#: cent of critical), they keep a point's cost bounded: a stiffness of p² = 10⁸ asks for
#: tens of thousands of Chebyshev terms per revolution, and 1e300 for non-finite ones.
MAX_FREQUENCY = 20.0
MAX_DAMPING = 10.0

#: Every rotor parameter, in the order of the :class:`RotorParameters` fields.
PARAMETERS: OrderedDict[str, ParameterSpec] = OrderedDict(
    (spec.key, spec)
    for spec in (
        ParameterSpec(
            "blades", "int", 1, "1 <= blades <= 12", "number of blades b", "count", 1, 12
        ),
        _float(
            "p", 1.2, "0 < p <= 20", "rotating flap frequency, p^2 = 1 + omega_beta^2", "per rev",
            low=0.0, high=MAX_FREQUENCY, low_inclusive=False,
        ),
        _float(
            "omega_zeta", 1.2, "0 < omega_zeta <= 20", "rotating lag frequency", "per rev",
            low=0.0, high=MAX_FREQUENCY, low_inclusive=False,
        ),
        _float(
            "mu", 0.4, "0 <= mu < 1", "advance ratio V cos(alpha) / (Omega R)",
            low=0.0, high=1.0, high_inclusive=False,
        ),
        _float(
            "gamma", 5.0, "0 < gamma <= 100", "Lock number rho a c R^4 / I",
            low=0.0, high=100.0, low_inclusive=False,
        ),
        _float(
            "ct_sigma", 0.2, "0 < ct_sigma <= 10", "thrust coefficient over solidity C_T / sigma",
            low=0.0, high=10.0, low_inclusive=False,
        ),
        _float(
            "sigma", 0.05, "0 < sigma < 1", "rotor solidity b c / (pi R)",
            low=0.0, high=1.0, low_inclusive=False, high_inclusive=False,
        ),
        _float("cd0", 0.01, "0 <= cd0 <= 1", "profile drag coefficient C_d0", low=0.0, high=1.0),
        ParameterSpec(
            "hinge", "choice", "flap-lag", "one of 'flap-lag', 'lag-flap'",
            "hinge sequence: flap-lag (the lag hinge flaps with the blade) or lag-flap",
            "-", choices=HINGES,
        ),
        _float(
            "zeta_beta", 0.0, "0 <= zeta_beta <= 10",
            "flap structural damping, fraction of critical",
            low=0.0, high=MAX_DAMPING,
        ),
        _float(
            "zeta_zeta", 0.0, "0 <= zeta_zeta <= 10",
            "lag structural damping, fraction of critical",
            low=0.0, high=MAX_DAMPING,
        ),
    )
)  # fmt: skip


@dataclass(frozen=True)
class RotorParameters:
    """One operating point of the isolated-blade flap-lag model (docs/model.md).

    All fields are validated against :data:`PARAMETERS` on construction.

    Attributes
    ----------
    blades : int
        Number of blades b, 1 … 12.
    p : float
        Rotating flap frequency (per rev), p² = 1 + ω_β².
    omega_zeta : float
        Rotating lag frequency ω_ζ (per rev).
    mu : float
        Advance ratio μ, 0 ≤ μ < 1.
    gamma : float
        Lock number γ.
    ct_sigma : float
        Thrust coefficient over solidity C_T/σ.
    sigma : float
        Solidity σ.
    cd0 : float
        Profile drag coefficient C_d0.
    hinge : {"flap-lag", "lag-flap"}
        Hinge sequence.
    zeta_beta, zeta_zeta : float
        Flap and lag structural damping, fractions of critical.

    Raises
    ------
    ConfigError
        When a value is of the wrong type or out of range.
    """

    blades: int = 1
    p: float = 1.2
    omega_zeta: float = 1.2
    mu: float = 0.4
    gamma: float = 5.0
    ct_sigma: float = 0.2
    sigma: float = 0.05
    cd0: float = 0.01
    hinge: str = "flap-lag"
    zeta_beta: float = 0.0
    zeta_zeta: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, PARAMETERS[f.name].validate(getattr(self, f.name)))

    @property
    def drag_ratio(self) -> float:
        """The drag ratio d = C_d0 / a of the section forces."""
        return self.cd0 / LIFT_SLOPE

    @property
    def thrust_coefficient(self) -> float:
        """C_T = σ · (C_T/σ)."""
        return self.sigma * self.ct_sigma

    def replace(self, **changes: Any) -> RotorParameters:
        """A copy with some fields changed (validated again).

        Raises
        ------
        ConfigError
            For an unknown key or an invalid value.
        """
        unknown = [k for k in changes if k not in PARAMETERS]
        if unknown:
            raise ConfigError(
                f"unknown rotor parameter {unknown[0]!r}; valid keys: {', '.join(PARAMETERS)}"
            )
        return _dc_replace(self, **changes)

    def as_dict(self) -> dict[str, float | int | str]:
        """The fields as an ordered ``{key: value}`` dict (the order of PARAMETERS)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}
