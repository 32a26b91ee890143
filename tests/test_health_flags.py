"""Health flags mean "really unsure": no `suspect` for a point that is right to tol.

Each case here was reported `suspect` although its exponent agreed with radau and
dop853 to ~1e-14; the independent values are those integrators at rtol = atol = 1e-13
(checked against each other), or the single blade for a rotor of identical blades.
"""

from __future__ import annotations

import numpy as np
import pytest

import rotorstab.model as model
from rotorstab.floquet import floquet
from rotorstab.sweep.point import evaluate_point

BASE = {
    "blades": 1, "p": 1.0, "omega_zeta": 1.2, "mu": 0.4, "gamma": 5.0, "ct_sigma": 0.2,
    "sigma": 0.05, "cd0": 0.01, "hinge": "flap-lag", "zeta_beta": 0.0, "zeta_zeta": 0.0,
}  # fmt: skip
#: The heavily loaded high-speed rotor whose Chebyshev estimate stalled at 1e-8.
FAST = {**BASE, "mu": 0.9, "gamma": 15.0, "ct_sigma": 0.05}


def _system(params, full_mbc=False):
    rotor = model.RotorParameters(**params)
    return model.build_system(rotor, model.trim(rotor), full_mbc=full_mbc)


def _reference(system):
    ref = floquet(system, "dop853", tol=1e-12, rtol=1e-13, atol=1e-13)
    check = floquet(system, "radau", tol=1e-12, rtol=1e-13, atol=1e-13)
    a, b = np.sort(ref.exponents.real), np.sort(check.exponents.real)
    assert np.max(np.abs(a - b)) < 1e-11  # the two references agree
    return a


@pytest.fixture(scope="module")
def fast():
    """The FAST rotor's system and reference exponents (the references are the slow part)."""
    system = _system(FAST)
    return system, _reference(system)


def _actual_error(result, reference):
    return float(np.max(np.abs(np.sort(result.exponents.real) - reference)))


@pytest.mark.parametrize("method", ["cheb-direct", "cheb-ss"])
def test_the_estimate_meets_tol_and_stays_above_the_actual_error(method, fast):
    system, reference = fast
    result = floquet(system, method, tol=1e-9)
    assert result.error_estimate <= 1e-9  # it was 1.8e-7 for cheb and cheb-direct
    assert result.error_estimate >= _actual_error(result, reference)


@pytest.mark.parametrize(
    ("params", "tol"),
    [
        (FAST, 1e-11),
        pytest.param(FAST, 1e-12, marks=pytest.mark.slow),
        pytest.param({**FAST, "mu": 0.6}, 1e-11, marks=pytest.mark.slow),
        pytest.param({**BASE, "omega_zeta": 0.7}, 1e-12, marks=pytest.mark.slow),
    ],
)
def test_the_estimate_at_the_rounding_floor_is_never_below_the_actual_error(params, tol):
    # Tight tolerances drive the expansion to the rounding floor, where the estimate is
    # the measured rounding level (the path that used to report the comparison's error).
    system = _system(params)
    result = floquet(system, "cheb", tol=tol)
    assert result.error_estimate >= _actual_error(result, _reference(system))


def test_a_fast_heavy_rotor_is_ok_not_suspect(fast):
    row = evaluate_point({**FAST, "index": 0}, "cheb", 1e-9, {}, False)
    assert row["status"] == "ok", row["reason"]
    reference = fast[1]
    assert abs(row["max_real_exponent"] - reference[-1]) <= 1e-9


@pytest.mark.parametrize(("p", "mu"), [(1.2, 0.9), pytest.param(1.0, 0.9, marks=pytest.mark.slow)])
def test_twelve_blades_full_mbc_are_ok_and_equal_the_single_blade(p, mu):
    params = {**FAST, "p": p, "mu": mu, "omega_zeta": 3.0, "blades": 12}
    row = evaluate_point({**params, "index": 0}, "cheb", 1e-9, {}, True)
    assert row["status"] == "ok", row["reason"]
    single = evaluate_point({**params, "blades": 1, "index": 0}, "cheb", 1e-9, {}, False)
    assert single["status"] == "ok"
    assert abs(row["max_real_exponent"] - single["max_real_exponent"]) <= 1e-9


def test_an_inconclusive_liouville_check_is_skipped_not_failed():
    # p = ω_ζ = 20 with lag damping 10 × critical: a multiplier below √eps of the
    # largest makes det Φ rounding noise (the limit is inf: "Liouville check inf > inf").
    params = {**BASE, "p": 20.0, "omega_zeta": 20.0, "mu": 0.95, "zeta_zeta": 10.0}
    row = evaluate_point({**params, "index": 0}, "cheb", 1e-9, {}, False)
    assert row["status"] == "ok", row["reason"]
    reference = floquet(_system(params), "radau", tol=1e-12, rtol=1e-13, atol=1e-13)
    assert abs(row["max_real_exponent"] - reference.max_real_exponent) <= 1e-9


def test_fixed_terms_alone_split_the_period_until_tol_is_met():
    # The README's `options: {terms: 24}` at the default point: one solve was off by
    # 4e-9 with an estimate of 2.6e-7 (suspect at tol 1e-9).
    system = _system({**BASE, "omega_zeta": 1.2, "p": 1.2})
    reference = floquet(system, "radau", tol=1e-12, rtol=1e-13, atol=1e-13)
    result = floquet(system, "cheb", tol=1e-9, terms=24)
    assert result.work["terms"] == 24 and result.work["subintervals"] >= 2
    error = abs(result.max_real_exponent - reference.max_real_exponent)
    assert error <= result.error_estimate <= 1e-9
    row = evaluate_point({**BASE, "p": 1.2, "index": 0}, "cheb", 1e-9, {"terms": 24}, False)
    assert row["status"] in ("ok", "unstable"), row["reason"]
    # Both fixed: one solve, as asked, and honestly flagged when short of tol.
    fixed = floquet(system, "cheb", tol=1e-9, terms=24, subintervals=1)
    assert fixed.work["subintervals"] == 1 and fixed.error_estimate > 1e-9
