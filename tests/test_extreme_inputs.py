"""Extreme but legal operating points: a right number, or a failed/suspect row with a reason.

μ up to 0.95, C_T/σ from 0.01 to 0.3, p and ω_ζ from 0.05 to 5 (and p = ω_ζ exactly),
γ from 0.5 to 20, zero profile drag, both hinge sequences, one blade and three blades
(full multi-blade system). ``evaluate_point(point, "cheb", 1e-8, {}, ...)`` must never
raise and never give NaN; a number it gives must match an independent reference — the
dop853 integrator at tol 1e-11 (rtol = atol = 1e-12) on the same system — to 1e-7.

The rows marked ``"no trim"`` are points where the moment trim has no solution (high
thrust on a very soft flap: the Newton iterates drive θ₀ to tens of radians and β₀ to
π/2); for those the row must be ``failed`` with the trim's reason, and the reference
trim must fail too (the sweep does not give up on points that have a trim).
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rotorstab.errors import ConvergenceError
from rotorstab.floquet import floquet
from rotorstab.model import PARAMETERS, RotorParameters, build_system, trim
from rotorstab.sweep.point import POINT_COLUMNS, TRIM_RESIDUAL_LIMIT, evaluate_point

AGREEMENT = 1e-7
BASE = {key: spec.default for key, spec in PARAMETERS.items()}

# (mu, ct_sigma, p, omega_zeta, gamma, cd0, hinge, blades, expected); "folded": a
# number that matches the reference, flagged suspect because the trim is no equilibrium
TABLE = [
    (0.95, 0.01, 5.0, 5.0, 0.5, 0.01, "lag-flap", 1, "number"),
    (0.95, 0.3, 1.0, 0.05, 0.5, 0.0, "flap-lag", 3, "number"),
    (0.5, 0.3, 1.15, 1.15, 0.5, 0.0, "flap-lag", 1, "number"),  # unstable, p = ω_ζ
    (0.0, 0.01, 5.0, 0.05, 20.0, 0.0, "flap-lag", 3, "number"),
    (0.95, 0.01, 5.0, 5.0, 20.0, 0.0, "lag-flap", 1, "number"),
    (0.95, 0.3, 1.15, 1.15, 20.0, 0.01, "flap-lag", 3, "number"),  # strongly unstable
    (0.95, 0.3, 0.05, 5.0, 0.5, 0.0, "lag-flap", 3, "folded"),
    (0.0, 0.01, 1.15, 1.15, 20.0, 0.0, "flap-lag", 1, "number"),  # hover, zero drag
    (0.95, 0.01, 5.0, 0.05, 0.5, 0.0, "flap-lag", 1, "number"),  # max exponent ~ -1e-7
    (0.5, 0.3, 5.0, 0.05, 20.0, 0.01, "flap-lag", 1, "folded"),
    (0.0, 0.3, 0.05, 0.05, 0.5, 0.0, "lag-flap", 1, "folded"),  # p = ω_ζ = 0.05
    (0.5, 0.01, 5.0, 5.0, 0.5, 0.0, "flap-lag", 3, "number"),  # p = ω_ζ = 5
    (0.95, 0.3, 0.05, 0.05, 0.5, 0.0, "flap-lag", 1, "no trim"),
    (0.0, 0.3, 0.05, 5.0, 20.0, 0.0, "lag-flap", 3, "no trim"),
    (0.5, 0.3, 1.0, 0.05, 20.0, 0.0, "flap-lag", 1, "no trim"),
]


def _point(mu, ct_sigma, p, omega_zeta, gamma, cd0, hinge, blades) -> dict:
    return {
        **BASE, "mu": mu, "ct_sigma": ct_sigma, "p": p, "omega_zeta": omega_zeta,
        "gamma": gamma, "cd0": cd0, "hinge": hinge, "blades": blades,
    }  # fmt: skip


def _reference(point: dict, full_mbc: bool) -> float:
    params = RotorParameters(**{k: point[k] for k in PARAMETERS})
    system = build_system(params, trim(params), full_mbc=full_mbc)
    return float(floquet(system, "dop853", tol=1e-11, rtol=1e-12, atol=1e-12).max_real_exponent)


def _check_row(point: dict, full_mbc: bool) -> dict:
    """The properties every row has, whatever its status."""
    row = evaluate_point(point, "cheb", 1e-8, {}, full_mbc)  # must not raise
    assert list(row) == POINT_COLUMNS
    for key, value in row.items():
        if isinstance(value, float):
            assert math.isfinite(value), (key, value)  # never NaN or inf in a row
    assert row["status"] in ("ok", "unstable", "suspect", "failed")
    if row["status"] in ("failed", "suspect"):
        assert isinstance(row["reason"], str) and row["reason"].strip()
    if row["status"] == "failed":
        assert row["max_real_exponent"] is None and row["stable"] is None
    else:
        assert isinstance(row["max_real_exponent"], float)
        assert row["stable"] == (row["max_real_exponent"] < 0.0)
    if row["status"] in ("ok", "unstable"):
        assert row["trim_residual"] <= TRIM_RESIDUAL_LIMIT
        assert row["reason"] is None
    return row


@pytest.mark.parametrize(
    ("mu", "ct_sigma", "p", "omega_zeta", "gamma", "cd0", "hinge", "blades", "expected"), TABLE
)
def test_extreme_point(mu, ct_sigma, p, omega_zeta, gamma, cd0, hinge, blades, expected):
    point = _point(mu, ct_sigma, p, omega_zeta, gamma, cd0, hinge, blades)
    full_mbc = blades == 3
    row = _check_row(point, full_mbc)
    if expected == "no trim":
        assert row["status"] == "failed" and "trim did not converge" in row["reason"]
        with pytest.raises(ConvergenceError):
            _reference(point, full_mbc)
        return
    if expected == "folded":
        # The trim converges to a blade folded past the hub plane (|β₀| or |ζ₀| > π/2):
        # the number is still docs/model.md's, but the row must say it is no equilibrium.
        assert row["status"] == "suspect" and "beyond ±π/2" in row["reason"]
    elif row["status"] == "suspect":
        # Extreme pitch or coning is outside the small-angle aerodynamics (docs/model-options.md,
        # "Validity"): still the model's number, flagged as such and for no other reason.
        reasons = row["reason"].split("; ")
        assert all("outside the small-angle model" in r for r in reasons), row["reason"]
    else:
        assert row["status"] in ("ok", "unstable"), row["reason"]
    assert abs(row["max_real_exponent"] - _reference(point, full_mbc)) <= AGREEMENT


def test_the_table_covers_every_extreme():
    # Guards the table itself: each limit of the brief appears in a row with a number.
    rows = [dict(zip(("mu", "ct", "p", "w", "g", "cd0", "hinge", "b", "e"), r, strict=True))
            for r in TABLE]  # fmt: skip
    numbers = [r for r in rows if r["e"] in ("number", "folded")]
    assert max(r["mu"] for r in numbers) == 0.95
    assert {0.01, 0.3} <= {r["ct"] for r in numbers}
    assert {0.05, 5.0} <= {r["p"] for r in numbers} and {0.05, 5.0} <= {r["w"] for r in numbers}
    assert any(r["p"] == r["w"] for r in numbers) and max(r["g"] for r in numbers) == 20.0
    assert any(r["cd0"] == 0.0 for r in numbers)
    assert {r["hinge"] for r in numbers} == {"flap-lag", "lag-flap"}
    assert {r["b"] for r in numbers} == {1, 3}


extreme = st.fixed_dictionaries(
    {
        "mu": st.sampled_from([0.0, 0.3, 0.7, 0.95]) | st.floats(0.0, 0.95),
        "ct_sigma": st.sampled_from([0.01, 0.3]) | st.floats(0.01, 0.3),
        "p": st.sampled_from([0.05, 1.0, 5.0]) | st.floats(0.05, 5.0),
        "omega_zeta": st.sampled_from([0.05, 1.0, 5.0]) | st.floats(0.05, 5.0),
        "gamma": st.sampled_from([0.5, 20.0]) | st.floats(0.5, 20.0),
        "cd0": st.sampled_from([0.0, 0.01]),
        "hinge": st.sampled_from(["flap-lag", "lag-flap"]),
        "blades": st.sampled_from([1, 3]),
        "same_frequency": st.booleans(),
    }
)


@pytest.mark.slow
@settings(max_examples=40, deadline=None)
@given(extreme)
def test_random_extreme_points(draw):
    same = draw.pop("same_frequency")
    point = {**BASE, **draw}
    if same:
        point["omega_zeta"] = point["p"]  # p = ω_ζ exactly
    full_mbc = point["blades"] == 3
    row = _check_row(point, full_mbc)
    if row["status"] == "failed":
        return  # with its reason (checked above)
    try:
        reference = _reference(point, full_mbc)
    except ConvergenceError:  # the reference integrator gave up: nothing to compare
        return
    if row["status"] != "suspect":
        assert abs(row["max_real_exponent"] - reference) <= AGREEMENT
