"""Validation and defaults of the rotor parameters (docs/model.md, table "Parameters")."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rotorstab.errors import ConfigError
from rotorstab.model import LIFT_SLOPE, PARAMETERS, RotorParameters

# docs/model.md, "Parameters", column "default" (a = 2π is fixed, not a key).
MODEL_DEFAULTS = {
    "blades": 1,
    "p": 1.2,
    "omega_zeta": 1.2,
    "mu": 0.4,
    "gamma": 5.0,
    "ct_sigma": 0.2,
    "sigma": 0.05,
    "cd0": 0.01,
    "hinge": "flap-lag",
    "zeta_beta": 0.0,
    "zeta_zeta": 0.0,
    # docs/model-options.md, column "default": every option off.
    "precone": 0.0,
    "kp_beta": 0.0,
    "kp_zeta": 0.0,
    "elastic_coupling": 0.0,
    "inertia": "second-degree",
    "trim": "moment",
    "theta0": None,
    "theta1c": None,
    "theta1s": None,
    # docs/dynamic-inflow.md: default uniform, the baseline.
    "inflow": "uniform",
}


def test_defaults_equal_model_table():
    assert RotorParameters().as_dict() == MODEL_DEFAULTS
    assert list(RotorParameters().as_dict()) == list(MODEL_DEFAULTS)  # field order
    assert {k: s.default for k, s in PARAMETERS.items()} == MODEL_DEFAULTS
    assert LIFT_SLOPE == 2 * math.pi


def test_spec_table_matches_dataclass():
    fields = dataclasses.fields(RotorParameters)
    assert [f.name for f in fields] == list(PARAMETERS)
    assert all(f.default == PARAMETERS[f.name].default for f in fields)
    for spec in PARAMETERS.values():
        assert spec.kind in ("float", "int", "choice")
        assert spec.allowed and spec.description and spec.unit


# One violation of every bound stated in the brief / docs/model.md.
BAD = [
    ("blades", 0),
    ("blades", 13),
    ("blades", 2.5),
    ("blades", 3.0),
    ("blades", True),
    ("blades", "2"),
    ("p", 0.0),
    ("p", -1.0),
    ("omega_zeta", 0.0),
    ("mu", -0.1),
    ("mu", 1.0),
    ("mu", 1.2),
    ("gamma", 0.0),
    ("ct_sigma", 0.0),
    ("sigma", 0.0),
    ("sigma", 1.0),
    ("cd0", -1e-3),
    ("zeta_beta", -0.01),
    ("zeta_zeta", -0.01),
    ("hinge", "flap_lag"),
    ("hinge", 1),
    ("p", math.nan),
    ("gamma", math.inf),
    ("cd0", "1e-2"),
    ("mu", None),
    ("mu", False),
    # Upper bounds: beyond them one point cost minutes (p = 1e4) or crashed (1e300).
    ("p", 20.000001),
    ("p", 1e300),
    ("omega_zeta", 1e6),
    ("gamma", 100.5),
    ("ct_sigma", 1e300),
    ("cd0", 1.5),
    ("zeta_beta", 1e10),
    ("zeta_zeta", 10.5),
    # The options' ranges (docs/model-options.md).
    ("precone", 0.30001),
    ("precone", -0.31),
    ("kp_beta", 3.01),
    ("kp_zeta", -3.5),
    ("elastic_coupling", -0.1),
    ("elastic_coupling", 1.01),
    ("inertia", "second_degree"),
    ("trim", "periodic"),
]


@pytest.mark.parametrize(("key", "value"), BAD)
def test_each_bound_raises_config_error_naming_key(key, value):
    with pytest.raises(ConfigError) as info:
        RotorParameters(**{key: value})
    message = str(info.value)
    assert message.startswith(f"{key} = {value!r}")
    assert PARAMETERS[key].allowed in message


def test_message_format():
    with pytest.raises(ConfigError, match=r"^mu = 1\.2 is out of range: allowed 0 <= mu < 1$"):
        RotorParameters(mu=1.2)


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("mu", 0.0),
        ("cd0", 0.0),
        ("blades", 12),
        ("blades", 1),
        ("hinge", "lag-flap"),
        ("p", 3),
        ("p", 20.0),
        ("omega_zeta", 20.0),
        ("gamma", 100.0),
        ("ct_sigma", 10.0),
        ("cd0", 1.0),
        ("zeta_beta", 10.0),
        ("zeta_zeta", 10.0),
        ("precone", -0.3),
        ("kp_beta", 3.0),
        ("kp_zeta", -3.0),
        ("elastic_coupling", 1.0),
        ("inertia", "exact"),
        ("trim", "moment-periodic"),
    ],
)
def test_edges_accepted(key, value):
    assert getattr(RotorParameters(**{key: value}), key) == value


def test_numpy_numbers_are_normalized():
    rp = RotorParameters(blades=np.int64(4), mu=np.float32(0.25), p=1)
    assert type(rp.blades) is int and rp.blades == 4
    assert type(rp.mu) is float and type(rp.p) is float


def test_replace_and_as_dict():
    rp = RotorParameters().replace(mu=0.1, hinge="lag-flap")
    assert rp.mu == 0.1 and rp.hinge == "lag-flap" and rp.p == 1.2
    with pytest.raises(ConfigError, match="mu = 2"):
        rp.replace(mu=2)
    with pytest.raises(ConfigError, match="unknown rotor parameter 'nu'"):
        rp.replace(nu=0.1)
    with pytest.raises(dataclasses.FrozenInstanceError):
        rp.mu = 0.2  # type: ignore[misc]
    assert RotorParameters(**rp.as_dict()) == rp


def test_derived_quantities():
    rp = RotorParameters()
    assert rp.drag_ratio == pytest.approx(0.01 / (2 * math.pi), rel=1e-15)
    assert rp.thrust_coefficient == pytest.approx(0.01, rel=1e-15)


def test_option_combinations():
    # R > 0 needs a flap spring (docs/model-options.md: "R > 0 needs p > 1").
    with pytest.raises(ConfigError, match=r"elastic_coupling = 0\.5 needs p > 1"):
        RotorParameters(elastic_coupling=0.5, p=1.0)
    # Controls belong to trim: fixed, which needs theta0; the cyclics default to 0.
    with pytest.raises(ConfigError, match="theta0 is a control for trim = 'fixed' only"):
        RotorParameters(theta0=0.2)
    with pytest.raises(ConfigError, match="needs the collective theta0"):
        RotorParameters(trim="fixed", theta1s=-0.1)
    fixed = RotorParameters(trim="fixed", theta0=0.3)
    assert (fixed.theta0, fixed.theta1c, fixed.theta1s) == (0.3, 0.0, 0.0)
    with pytest.raises(ConfigError, match=r"theta1c = 0\.61 is out of range"):
        RotorParameters(trim="fixed", theta0=0.3, theta1c=0.61)
    assert RotorParameters().options_off and not RotorParameters(kp_zeta=0.1).options_off
