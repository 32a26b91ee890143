"""The ``expect:`` section: parsing (errors with file and line), matching, checking."""

from __future__ import annotations

import itertools
import json
import textwrap

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from rotorstab.sweep.case import CaseError, parse_case
from rotorstab.sweep.expect import check_expectations

GRID = """\
name: t
parameters:
  p: [1.0, 1.2]
  omega_zeta: {start: 0.1, stop: 0.5, num: 5}
  mu: [0.0, 0.4]
"""
#: The grid above, in table order (last key fastest), written out independently.
POINTS = list(itertools.product([1.0, 1.2], [0.1, 0.2, 0.3, 0.4, 0.5], [0.0, 0.4]))


def parse(expect: str):
    return parse_case(GRID + textwrap.dedent(expect), "c.yaml")


def error(expect: str) -> str:
    """The one-line message of a refused section (its line numbers count from GRID)."""
    with pytest.raises(CaseError) as info:
        parse(expect)
    text = str(info.value)
    assert "\n" not in text and text.startswith("c.yaml:")
    return text


def columns(status, nu):
    p, w, mu = (np.array([pt[i] for pt in POINTS], dtype=object) for i in range(3))
    return {
        "index": np.arange(len(POINTS)), "p": p, "omega_zeta": w, "mu": mu,
        "status": np.array(status, dtype=object), "max_real_exponent": np.array(nu, float),
    }  # fmt: skip


def outcome(expect: str, status, nu):
    case = parse(expect)
    return check_expectations(case.expect, columns(status, nu), label_keys=["p", "omega_zeta"])


# ----------------------------------------------------------------------------- parsing
def test_no_section_no_expectations():
    assert parse_case(GRID, "c.yaml").expect is None


def test_the_issue_example_parses():
    case = parse("""\
        expect:
          stable: any
          max_real_exponent: {max: 0.5}
          points:
            - {p: 1.2, omega_zeta: 0.2, mu: 0.4, stable: false}
            - {p: 1.0, omega_zeta: 0.5, mu: 0.4, stable: true, max_real_exponent: {max: -0.001}}
        """)
    e = case.expect
    assert e.stable == "any" and e.bounds.max == 0.5 and e.bounds.min is None
    assert [pt.line for pt in e.points] == [10, 11]
    assert e.points[1].values == (("p", 1.0), ("omega_zeta", 0.5), ("mu", 0.4))
    assert e.points[1].stable is True and e.points[1].bounds.max == -0.001


def test_expectations_do_not_change_the_digest():
    # The journal's identity: adding expectations must not invalidate a resume.
    assert parse("expect:\n  stable: all\n").digest() == parse_case(GRID, "c.yaml").digest()


@pytest.mark.parametrize(
    ("expect", "where"),
    [
        ("expect:\n  stabel: all\n", "c.yaml:7: expect.stabel: unknown key"),
        ("expect:\n  points:\n    - {p: 1.0, colour: red, stable: true}\n",
         "c.yaml:8: expect.points[0].colour: unknown key"),
        ("expect:\n  max_real_exponent: {max: 1, mean: 0}\n",
         "c.yaml:7: expect.max_real_exponent.mean: unknown key"),
    ],
)  # fmt: skip
def test_unknown_keys_name_file_line_and_key(expect, where):
    text = error(expect)
    assert text.startswith(where)
    assert "allowed:" in text


def test_points_off_the_grid_are_refused_with_the_axis_values():
    text = error("expect:\n  points:\n    - {p: 1.0,\n       omega_zeta: 0.25, stable: true}\n")
    assert text.startswith("c.yaml:9: expect.points[0].omega_zeta: 0.25 is not on the grid")
    assert "0.1, 0.2, 0.3, 0.4, 0.5" in text
    assert "hinge: 'lag-flap' is not on the grid" in error(
        "expect:\n  points:\n    - {hinge: lag-flap, stable: true}\n"
    )
    assert "blades: 2 is not on the grid" in error(
        "expect:\n  points:\n    - {blades: 2, stable: true}\n"
    )


def test_floats_match_within_the_grid_spacing_not_exactly():
    # 0.1 + 0.2 is 0.30000000000000004, the grid's 0.3 is float('0.3').
    assert 0.1 + 0.2 != 0.3
    case = parse(f"expect:\n  points:\n    - {{omega_zeta: {0.1 + 0.2!r}, stable: true}}\n")
    assert case.expect.points[0].values == (("omega_zeta", 0.3),)
    # A thousandth of the spacing (0.1) off is a different value, not a rounding error.
    off = "expect:\n  points:\n    - {omega_zeta: 0.3001, stable: true}\n"
    assert "is not on the grid" in error(off)
    # A one-value axis: relative to the value.
    case = parse_case(
        "parameters:\n  gamma: 5.0\nexpect:\n  points:\n"
        "    - {gamma: 5.000000000001, stable: true}\n",
        "c.yaml",
    )
    assert case.expect.points[0].values == (("gamma", 5.0),)


@pytest.mark.parametrize(
    ("expect", "start"),
    [
        ("expect:\n  max_real_exponent: {min: 0.1, max: -0.1}\n",
         "c.yaml:7: expect.max_real_exponent: min 0.1 > max -0.1"),
        ("expect:\n  stable: all\n  max_real_exponent: {min: 0}\n",
         "c.yaml:8: expect.max_real_exponent: a stable point"),
        ("expect:\n  stable: none\n  max_real_exponent: {max: -0.01}\n",
         "c.yaml:8: expect.max_real_exponent: an unstable point"),
        ("expect:\n  points:\n    - {p: 1.0, stable: true, max_real_exponent: {min: 0.001}}\n",
         "c.yaml:8: expect.points[0].max_real_exponent: a stable point"),
        ("expect:\n  stable: all\n  points:\n    - {p: 1.0, stable: false}\n",
         "c.yaml:9: expect.points[0].stable: stable: false contradicts expect.stable: all"),
        ("expect:\n  max_real_exponent: {max: -0.1}\n  points:\n"
         "    - {p: 1.0, max_real_exponent: {min: 0.0}}\n",
         "c.yaml:9: expect.points[0].max_real_exponent: "),
        # Overlapping partial sets (p = 1.0 and mu = 0.4 share five grid points).
        ("expect:\n  points:\n    - {p: 1.0, stable: false}\n    - {mu: 0.4, stable: true}\n",
         "c.yaml:9: expect.points[1].stable: stable: true contradicts expect.points[0] (line 8)"),
    ],
)  # fmt: skip
def test_contradictions_are_refused_at_their_line(expect, start):
    assert error(expect).startswith(start)


def test_points_that_do_not_overlap_may_differ():
    case = parse(
        "expect:\n  points:\n    - {p: 1.0, stable: false}\n    - {p: 1.2, stable: true}\n"
    )
    assert [pt.stable for pt in case.expect.points] == [False, True]


@pytest.mark.parametrize(
    ("expect", "part"),
    [
        ("expect:\n  stable: true\n", "expect.stable: true/false is not a verdict"),
        ("expect:\n  stable: most\n", "expect.stable: 'most' is not a verdict"),
        ("expect:\n  allow: [failed]\n", "expect.allow: 'failed' cannot be allowed"),
        ("expect:\n  points: []\n", "expect.points: expected a non-empty list"),
        ("expect:\n  points:\n    - {stable: true}\n", "names no parameter"),
        ("expect:\n  points:\n    - {p: 1.0}\n", "expects nothing of the point"),
        ("expect:\n  points:\n    - {p: 1.0, stable: yes please}\n", "is not a boolean"),
        ("expect:\n  max_real_exponent: {}\n", "no bound given"),
        ("expect:\n  max_real_exponent: {max: .nan}\n", "is not a finite number"),
        ("expect:\n  max_real_exponent: -0.001\n", "expected a mapping"),
        ("expect: {}\n", "expect: expects nothing"),
        ("expect:\n  points:\n    - !!python/object:os.system {p: 1}\n", "is not allowed"),
    ],
)
def test_bad_values_are_one_line_errors(expect, part):
    assert part in error(expect)


# ----------------------------------------------------------------------------- checking
#: p = 1.0 unstable at mu = 0.4, everything else stable (hand-made results).
STATUS = ["unstable" if (p == 1.0 and mu == 0.4) else "ok" for p, _w, mu in POINTS]
NU = [0.002 if s == "unstable" else -0.003 for s in STATUS]


def test_grid_wide_verdicts_count_the_unstable_points():
    (all_,) = outcome("expect:\n  stable: all\n", STATUS, NU)
    assert not all_.passed and all_.failing == 5 and all_.points == 20
    assert all_.reason.startswith("5 of 20 points fail: point 1 (p=1, omega_zeta=0.1) (unstable")
    assert all_.where == "c.yaml:7: expect.stable"
    assert "and 2 more" in all_.reason  # three examples named
    (none,) = outcome("expect:\n  stable: none\n", STATUS, NU)
    assert not none.passed and none.failing == 15
    (any_,) = outcome("expect:\n  stable: any\n", STATUS, NU)
    assert any_.passed
    (any_,) = outcome("expect:\n  stable: any\n", ["unstable"] * 20, [0.1] * 20)
    assert not any_.passed and "no stable point (20 unstable)" in any_.reason
    (all_,) = outcome("expect:\n  stable: all\n", ["ok"] * 20, [-0.1] * 20)
    assert all_.passed


def test_bounds_on_every_point():
    (check,) = outcome("expect:\n  max_real_exponent: {max: 0.001}\n", STATUS, NU)
    assert not check.passed and check.failing == 5
    (check,) = outcome("expect:\n  max_real_exponent: {min: -0.003, max: 0.002}\n", STATUS, NU)
    assert check.passed  # inclusive bounds: both values lie on them


def test_partial_points_check_every_match():
    checks = outcome(
        "expect:\n  points:\n    - {p: 1.0, stable: false}\n"
        "    - {p: 1.0, mu: 0.4, stable: false}\n"
        "    - {p: 1.2, omega_zeta: 0.30000000000000004, stable: true,"
        " max_real_exponent: {max: -0.001}}\n",
        STATUS, NU,
    )  # fmt: skip
    assert [c.points for c in checks] == [10, 5, 2]
    assert [c.passed for c in checks] == [False, True, True]
    assert checks[0].failing == 5  # p = 1.0 at mu = 0.0 is stable
    assert checks[2].name == "p=1.2, omega_zeta=0.3: stable true and max_real_exponent <= -0.001"


def test_suspect_and_failed_points_fail_unless_suspect_is_allowed():
    status, nu = list(STATUS), list(NU)
    status[0], nu[0] = "suspect", -0.004  # stable by its number, but a health check failed
    status[2], nu[2] = "failed", np.nan
    expect = "expect:\n  points:\n    - {p: 1.0, mu: 0.0, stable: true}\n"
    (check,) = outcome(expect, status, nu)
    assert check.failing == 2 and "suspect, max_real_exponent = -0.004, not allowed" in check.reason
    assert "point 2 (p=1, omega_zeta=0.2) (failed)" in check.reason
    (check,) = outcome(expect.replace("true}", "true, allow: [suspect]}"), status, nu)
    assert check.failing == 1 and "(failed)" in check.reason  # failed cannot be allowed
    (check,) = outcome("expect:\n  allow: [suspect]\n" + expect[8:], status, nu)
    assert check.failing == 1
    # A point's own allow replaces the section's: [] trusts nothing again.
    (check,) = outcome(
        "expect:\n  allow: [suspect]\n" + expect[8:].replace("true}", "true, allow: []}"),
        status,
        nu,
    )
    assert check.failing == 2
    # A suspect point is trusted for bounds too, and its number then decides.
    (check,) = outcome("expect:\n  allow: suspect\n  max_real_exponent: {max: 0.01}\n", status, nu)
    assert check.failing == 1  # only the failed point
    # stable: any is not satisfied by a suspect point alone.
    (check,) = outcome("expect:\n  stable: any\n", ["suspect"] * 20, [-0.1] * 20)
    assert not check.passed


# ----------------------------------------------------------------------------- fuzzing
_KEYS = st.sampled_from(
    ["stable", "max_real_exponent", "allow", "points", "min", "max", "p", "omega_zeta", "mu",
     "hinge", "blades", "colour"]
)  # fmt: skip
_SCALARS = st.one_of(
    st.none(), st.booleans(), st.integers(-3, 3), st.floats(allow_nan=True),
    st.sampled_from([1.0, 1.2, 0.3, 0.4, "all", "none", "any", "suspect", "failed", "flap-lag"]),
)  # fmt: skip
_VALUES = st.recursive(
    _SCALARS,
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(_KEYS, inner, max_size=4),
    max_leaves=12,
)


@settings(max_examples=300, deadline=None)
@given(st.dictionaries(_KEYS, _VALUES, max_size=4))
def test_random_sections_give_expectations_or_a_one_line_error(section):
    text = GRID + yaml.safe_dump({"expect": section})
    try:
        case = parse_case(text, "c.yaml")
    except CaseError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("c.yaml")
        return
    # What parses must check without error on any results.
    status = ["ok", "unstable", "suspect", "failed"] * 5
    checks = check_expectations(case.expect, columns(status, [-0.1, 0.1, -0.1, np.nan] * 5))
    assert all(check.passed or check.reason for check in checks)


def test_run_json_records_the_resolved_section():
    case = parse(
        f"expect:\n  stable: any\n  points:\n    - {{omega_zeta: {0.1 + 0.2!r}, stable: true}}\n"
    )
    section = json.loads(json.dumps(case.resolved(), allow_nan=False))["expect"]
    assert section["stable"] == "any" and section["points"][0]["omega_zeta"] == 0.3
    assert "expect" not in parse_case(GRID, "c.yaml").resolved()


def test_a_point_may_carry_a_name_for_the_reports():
    checks = outcome(
        "expect:\n  points:\n    - {name: soft lag in hover, p: 1.0, mu: 0.0, stable: true}\n",
        STATUS, NU,
    )  # fmt: skip
    assert checks[0].name == "soft lag in hover: stable true" and checks[0].passed
    assert "is not a label" in error("expect:\n  points:\n    - {name: 3, p: 1.0, stable: true}\n")
