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
from collections.abc import Mapping
from dataclasses import dataclass, fields
from dataclasses import replace as _dc_replace
from typing import Any, Literal

from rotorstab.errors import ConfigError

__all__ = [
    "CONTROLS",
    "HINGES",
    "INERTIAS",
    "INFLOWS",
    "LIFT_SLOPE",
    "PARAMETERS",
    "TRIMS",
    "ParameterSpec",
    "RotorParameters",
    "context_for",
]

#: Lift-curve slope a of the blade sections, fixed at 2π per radian (docs/model.md).
LIFT_SLOPE: float = 2.0 * math.pi

#: The two hinge sequences: the lag hinge flaps with the blade, or the flap hinge lags.
HINGES: tuple[str, ...] = ("flap-lag", "lag-flap")

#: Inertia models: Kaza & Kvaternik's second-degree terms (the baseline) or the rigid
#: blade's exact Lagrange equations (docs/model-options.md).
INERTIAS: tuple[str, ...] = ("second-degree", "exact")

#: Trim kinds: constant-state moment trim (the baseline), the same moment trim on the
#: periodic orbit with every harmonic, or given (fixed) controls.
TRIMS: tuple[str, ...] = ("moment", "moment-periodic", "fixed")

#: Inflow models of the perturbations: uniform quasi-steady (the baseline) or the
#: three-state dynamic inflow of Pitt & Peters (1981) (docs/dynamic-inflow.md).
INFLOWS: tuple[str, ...] = ("uniform", "pitt-peters")

#: The control keys, given only with ``trim: fixed``.
CONTROLS: tuple[str, ...] = ("theta0", "theta1c", "theta1s")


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
    symbol : str
        The physics symbol, for legends and tables (e.g. ``"K_Pβ"``).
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
    symbol: str = ""

    def validate(self, value: Any) -> float | int | str | None:
        """Check one value and return it normalized (float, int or str).

        Only genuine numbers are accepted for numeric keys: strings such as ``"1e-2"``
        are the case-file parser's job to convert, and booleans are refused although
        Python counts them as integers.

        Raises
        ------
        ConfigError
            Naming the key, the value and the allowed range.
        """
        if value is None and self.default is None:  # an optional key left out
            return None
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
#: Bounds of the options (docs/model-options.md).
MAX_PRECONE = 0.3
MAX_COUPLING = 3.0
MAX_CONTROL = 0.6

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
        _float(
            "precone", 0.0, "|precone| <= 0.3", "precone angle beta_pc (up positive)", "rad",
            low=-MAX_PRECONE, high=MAX_PRECONE, symbol="β_pc",
        ),
        _float(
            "kp_beta", 0.0, "|kp_beta| <= 3",
            "pitch-flap coupling K_Pbeta = tan(delta_3); > 0: nose down as the blade flaps up",
            low=-MAX_COUPLING, high=MAX_COUPLING, symbol="K_Pβ",
        ),
        _float(
            "kp_zeta", 0.0, "|kp_zeta| <= 3",
            "pitch-lag coupling K_Pzeta; > 0: nose down as the blade leads",
            low=-MAX_COUPLING, high=MAX_COUPLING, symbol="K_Pζ",
        ),
        _float(
            "elastic_coupling", 0.0, "0 <= elastic_coupling <= 1 (> 0 needs p > 1)",
            "Ormiston-Hodges elastic coupling R (fraction of the flexibility outboard of pitch)",
            low=0.0, high=1.0, symbol="R",
        ),
        ParameterSpec(
            "inertia", "choice", "second-degree", "one of 'second-degree', 'exact'",
            "inertia terms: second-degree (Kaza & Kvaternik) or exact (rigid-blade Lagrange)",
            "-", choices=INERTIAS,
        ),
        ParameterSpec(
            "trim", "choice", "moment", "one of 'moment', 'moment-periodic', 'fixed'",
            "trim: moment (constant state), moment-periodic (periodic orbit) or fixed controls",
            "-", choices=TRIMS,
        ),
        _float(
            "theta0", None, "|theta0| <= 0.6, only with trim: fixed",
            "collective pitch for trim: fixed", "rad",
            low=-MAX_CONTROL, high=MAX_CONTROL, symbol="θ₀",
        ),
        _float(
            "theta1c", None, "|theta1c| <= 0.6, only with trim: fixed (default 0)",
            "lateral cyclic pitch (cos psi) for trim: fixed", "rad",
            low=-MAX_CONTROL, high=MAX_CONTROL, symbol="θ₁c",
        ),
        _float(
            "theta1s", None, "|theta1s| <= 0.6, only with trim: fixed (default 0)",
            "longitudinal cyclic pitch (sin psi) for trim: fixed", "rad",
            low=-MAX_CONTROL, high=MAX_CONTROL, symbol="θ₁s",
        ),
        ParameterSpec(
            "inflow", "choice", "uniform", "one of 'uniform', 'pitt-peters'",
            "perturbation inflow: uniform (quasi-steady) or pitt-peters (3 dynamic states)",
            "-", choices=INFLOWS,
        ),
    )
)  # fmt: skip

_SYMBOLS = {
    "blades": "b", "p": "p", "omega_zeta": "ω_ζ", "mu": "μ", "gamma": "γ",
    "ct_sigma": "C_T/σ", "sigma": "σ", "cd0": "C_d0", "zeta_beta": "ζ_β", "zeta_zeta": "ζ_ζ",
}  # fmt: skip
for _key, _symbol in _SYMBOLS.items():
    PARAMETERS[_key] = _dc_replace(PARAMETERS[_key], symbol=_symbol)


def context_for(key: str, value: Any) -> dict[str, Any]:
    """Other fields that let ``RotorParameters(**{key: value}, **context)`` check one value.

    A control is valid only with ``trim="fixed"``, and that trim only with a theta0;
    every other key is checked on its own.
    """
    if key in CONTROLS:
        return {"trim": "fixed", **({} if key == "theta0" else {"theta0": 0.0})}
    if key == "trim" and value == "fixed":
        return {"theta0": 0.0}
    return {}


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
    precone : float
        Precone β_pc (rad), the flap angle at which the flap spring is unloaded.
    kp_beta, kp_zeta : float
        Pitch-flap (tan δ₃) and pitch-lag couplings: θ gains −K_Pβ β − K_Pζ ζ.
    elastic_coupling : float
        Ormiston–Hodges R: the fraction of the flap and lag flexibility that pitches
        with the blade (0 = all at the hub, the baseline).
    inertia : {"second-degree", "exact"}
        Inertia terms of the equations of motion.
    trim : {"moment", "moment-periodic", "fixed"}
        How the steady state is found.
    theta0, theta1c, theta1s : float or None
        The controls (rad), given only with ``trim="fixed"`` (θ₀ required, the
        cyclics default to 0); None otherwise.
    inflow : {"uniform", "pitt-peters"}
        Inflow of the perturbation equations: uniform (the baseline) or the three
        Pitt–Peters states, which couple the blades (the trim is the same).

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
    precone: float = 0.0
    kp_beta: float = 0.0
    kp_zeta: float = 0.0
    elastic_coupling: float = 0.0
    inertia: str = "second-degree"
    trim: str = "moment"
    theta0: float | None = None
    theta1c: float | None = None
    theta1s: float | None = None
    inflow: str = "uniform"

    def __post_init__(self) -> None:
        # Normalized in place (the instance is frozen to its users, not to itself).
        values, valid = self.__dict__, _VALID
        for name in _FIELD_NAMES:
            value = values[name]
            try:
                values[name] = valid[name, type(value), value]
            except (KeyError, TypeError):
                values[name] = _validated(name, value)
        if self.elastic_coupling > 0.0 and not self.p > 1.0:
            raise ConfigError(
                f"elastic_coupling = {self.elastic_coupling} needs p > 1 (a flap spring), "
                f"got p = {self.p}"
            )
        given = [k for k in CONTROLS if getattr(self, k) is not None]
        if self.trim == "fixed":
            if self.theta0 is None:
                raise ConfigError("trim = 'fixed' needs the collective theta0 (rad)")
            for key in ("theta1c", "theta1s"):
                if getattr(self, key) is None:
                    object.__setattr__(self, key, 0.0)
        elif given:
            raise ConfigError(
                f"{given[0]} is a control for trim = 'fixed' only, but trim = {self.trim!r} "
                "computes the controls"
            )

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> RotorParameters:
        """``RotorParameters(**{k: values[k] for k in PARAMETERS if k in values})``.

        The same object, validated the same way (other keys are ignored), without the
        keyword call: the batch path builds one per grid point.

        Raises
        ------
        ConfigError
            When a value is of the wrong type or out of range.
        """
        obj = object.__new__(cls)
        state = obj.__dict__
        state.update(_DEFAULTS)
        for name in _FIELD_NAMES:
            if name in values:
                state[name] = values[name]
        obj.__post_init__()
        return obj

    @property
    def drag_ratio(self) -> float:
        """The drag ratio d = C_d0 / a of the section forces."""
        return self.cd0 / LIFT_SLOPE

    @property
    def thrust_coefficient(self) -> float:
        """C_T = σ · (C_T/σ)."""
        return self.sigma * self.ct_sigma

    @property
    def options_off(self) -> bool:
        """True when every option has its default: the model is the baseline."""
        return (
            self.precone == 0.0
            and self.kp_beta == 0.0
            and self.kp_zeta == 0.0
            and self.elastic_coupling == 0.0
            and self.inertia == "second-degree"
            and self.trim == "moment"
            and self.inflow == "uniform"
        )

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

    def as_dict(self) -> dict[str, float | int | str | None]:
        """The fields as an ordered ``{key: value}`` dict (the order of PARAMETERS)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


#: The field names of :class:`RotorParameters`, in order (``fields()`` per object is slow).
_FIELD_NAMES = tuple(f.name for f in fields(RotorParameters))
_DEFAULTS = {f.name: f.default for f in fields(RotorParameters)}
#: Values already validated, by (key, type, value): a sweep's points repeat most of
#: their values, and validating each again was most of the cost of building a point's
#: parameters (28 µs of a 0.3 ms batched point). Bounded: cleared when full.
_VALID: dict[tuple[str, type, Any], Any] = {}
_VALID_SIZE = 4096


def _validated(key: str, value: Any) -> Any:
    """``PARAMETERS[key].validate(value)``, remembered for values that passed.

    The type is part of the key: 1 and 1.0 are equal, but only one is a valid ``blades``
    (and -0.0, equal to 0.0, validates to 0.0 either way).
    """
    memo = (key, type(value), value)
    try:
        return _VALID[memo]
    except KeyError:
        pass
    except TypeError:  # an unhashable value: validate refuses it below
        return PARAMETERS[key].validate(value)
    result = PARAMETERS[key].validate(value)
    if len(_VALID) >= _VALID_SIZE:
        _VALID.clear()
    _VALID[memo] = result
    return result
