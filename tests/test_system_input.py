"""PeriodicSystem and FourierSeries refuse malformed input with a FloquetInputError.

Every refusal names the role (mass, damping, stiffness, A, period, repeats) so the
caller can tell which argument to fix; none may surface as a raw numpy or Python
exception, and none may give a silently wrong result.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from rotorstab import METHODS, FloquetInputError, FourierSeries, floquet
from rotorstab import PeriodicSystem as P
from rotorstab.model import RotorParameters, build_system, trim

T = 2.0 * math.pi


def _series(harmonics: dict[int, float], n: int = 1) -> FourierSeries:
    """A real series with the given cosine amplitudes (harmonic -> value) on the diagonal."""
    cos = np.zeros((max(harmonics) + 1, n, n))
    for k, value in harmonics.items():
        cos[k] = value * np.eye(n)
    return FourierSeries(cos=cos, sin=np.zeros_like(cos), period=T)


# ------------------------------------------------------------------ 1. repeats
def _stiffness_period_pi(t):
    return [[1.0 + 0.3 * np.cos(2.0 * t)]]


def test_callable_with_wrong_repeats_is_refused():
    # Period π: over T/3 the coefficients do not determine the rest of the period.
    with pytest.raises(FloquetInputError, match=r"stiffness.*do not repeat 3 times per period"):
        P.from_second_order(np.eye(1), [[0.2]], _stiffness_period_pi, T, repeats=3)


def test_callable_with_right_repeats_gives_the_full_period_answer():
    one = P.from_second_order(np.eye(1), [[0.2]], _stiffness_period_pi, T, repeats=1)
    two = P.from_second_order(np.eye(1), [[0.2]], _stiffness_period_pi, T, repeats=2)
    assert two.repeats == 2
    full, half = floquet(one, "cheb", tol=1e-9), floquet(two, "cheb", tol=1e-9)
    assert half.max_real_exponent == pytest.approx(full.max_real_exponent, abs=1e-8)
    np.testing.assert_allclose(half.ftm, full.ftm, atol=1e-8)


def test_callable_with_far_too_many_repeats_is_refused():
    # A sub-period of T/10⁶ is tiny: comparing only t with t + T/repeats would see a
    # smooth T-periodic function as repeating. The check also compares distant copies.
    with pytest.raises(FloquetInputError, match="A: the coefficients do not repeat"):
        P.from_first_order(lambda t: [[-0.1 + 0.5 * np.cos(t)]], T, repeats=10**6)


@pytest.mark.parametrize("vectorized", [False, True])
def test_vectorized_callable_repeats_are_checked_too(vectorized):
    def a(t):
        return -0.1 + 0.5 * np.cos(2.0 * np.asarray(t))[..., None, None]

    assert P.from_first_order(a, T, vectorized=vectorized, repeats=2).repeats == 2
    with pytest.raises(FloquetInputError, match="A: the coefficients do not repeat 4 times"):
        P.from_first_order(a, T, vectorized=vectorized, repeats=4)


@pytest.mark.parametrize(("repeats", "accepted"), [(1, True), (2, True), (3, False), (4, False)])
def test_fourier_repeats_is_checked_exactly(repeats, accepted):
    stiffness = _series({0: 1.0, 2: 0.3})
    if accepted:
        system = P.from_second_order(np.eye(1), [[0.2]], stiffness, T, repeats=repeats)
        assert system.repeats == repeats
    else:
        with pytest.raises(FloquetInputError, match=rf"stiffness.*repeat {repeats} times.*2"):
            P.from_second_order(np.eye(1), [[0.2]], stiffness, T, repeats=repeats)


def test_fourier_repeats_ignores_rounding_level_harmonics_only():
    # Harmonic 1 at 1e-14 of the largest coefficient is rounding; at 1e-6 it is real.
    assert P.from_first_order(_series({0: -0.1, 1: 1e-15, 2: 0.1}), T, repeats=2).repeats == 2
    with pytest.raises(FloquetInputError, match="harmonic 1"):
        P.from_first_order(_series({0: -0.1, 1: 1e-7, 2: 0.1}), T, repeats=2)


def test_constant_coefficients_repeat_any_number_of_times():
    assert P.from_second_order(np.eye(1), [[0.2]], [[1.0]], T, repeats=7).repeats == 7


@pytest.mark.parametrize(
    "repeats", [True, np.True_, False, 0, -1, 2.5, math.nan, math.inf, "2", [2]]
)
def test_repeats_that_is_no_positive_integer_is_refused(repeats):
    with pytest.raises(FloquetInputError, match="repeats must be a positive integer"):
        P.from_first_order([[-0.1]], T, repeats=repeats)


@pytest.mark.parametrize("repeats", [np.int64(2), np.int32(2), np.uint8(2), 2.0])
def test_repeats_as_numpy_int_or_integral_float_is_accepted(repeats):
    system = P.from_first_order(_series({0: -0.1, 2: 0.1}), T, repeats=repeats)
    assert system.repeats == 2
    assert type(system.repeats) is int


#: The detected repeats of the rotor's multi-blade systems (docs/model.md).
MODEL_REPEATS = {1: 1, 2: 1, 3: 3, 4: 2, 5: 5, 6: 3}


@pytest.mark.parametrize("blades", sorted(MODEL_REPEATS))
def test_model_systems_accept_their_repeats_and_refuse_a_wrong_one(blades):
    params = RotorParameters(blades=blades)
    system = build_system(params, trim(params), full_mbc=True)
    assert system.repeats == MODEL_REPEATS[blades]
    roles = [system.fourier(r) for r in ("mass", "damping", "stiffness")]
    again = P.from_second_order(*roles, system.period, repeats=system.repeats)
    assert again.repeats == system.repeats
    with pytest.raises(FloquetInputError, match="do not repeat"):
        P.from_second_order(*roles, system.period, repeats=2 * system.repeats)


# ------------------------------------------------------------- 2. real values
def test_complex_constant_is_refused_not_truncated():
    with pytest.raises(FloquetInputError, match="mass must be real"):
        P.from_second_order(np.eye(1) * (1 + 1j), [[0.2]], [[1.0]], T)


def test_complex_with_zero_imaginary_part_is_the_real_matrix():
    # Documented: a complex array whose imaginary parts are exactly zero is accepted.
    complex_system = P.from_second_order(np.eye(2) + 0j, np.eye(2) * 0.2, np.eye(2) + 0j, T)
    real_system = P.from_second_order(np.eye(2), np.eye(2) * 0.2, np.eye(2), T)
    np.testing.assert_array_equal(complex_system.state_matrix(0.3), real_system.state_matrix(0.3))
    assert complex_system.state_matrix(0.3).dtype == np.float64


@pytest.mark.parametrize("part", ["cos", "sin"])
def test_complex_fourier_coefficients_are_refused(part):
    coeffs = {"cos": np.ones((2, 1, 1)), "sin": np.zeros((2, 1, 1))}
    coeffs[part] = coeffs[part] + np.array([0.0, 1j])[:, None, None]
    with pytest.raises(FloquetInputError, match=f"Fourier {part} coefficients must be real"):
        FourierSeries(**coeffs, period=T)


@pytest.mark.parametrize("vectorized", [False, True])
def test_complex_callable_is_refused(vectorized):
    def a(t):
        return -0.1 + 0.5j * np.sin(np.asarray(t))[..., None, None]

    with pytest.raises(FloquetInputError, match=r"^A .*must be real"):
        P.from_first_order(a, T, vectorized=vectorized)


# -------------------------------------------------------- 3. malformed entries
@pytest.mark.parametrize("role", ["mass", "damping", "stiffness"])
@pytest.mark.parametrize(
    "bad", [[["a"]], [["1.0"]], [[1, 2], [3]], [[10**400]], [[None]], [[1 + 2j]]], ids=repr
)
def test_malformed_constant_names_its_role(role, bad):
    coeffs = {"mass": np.eye(1), "damping": [[0.2]], "stiffness": [[1.0]], role: bad}
    with pytest.raises(FloquetInputError, match=rf"^{role} must be (a )?real") as info:
        P.from_second_order(**coeffs, period=T)
    if "must be real;" not in str(info.value):
        assert "(n, n)" in str(info.value)


@pytest.mark.parametrize(
    ("func", "vectorized", "match"),
    [
        (lambda t: "x", False, r"A at t = 0 must be a real \(n, n\) array"),
        (lambda t: [["a"]], False, r"A at t = 0 must be a real \(n, n\) array"),
        (lambda t: [[1.0, 2.0], [3.0]], False, r"A at t = 0 must be a real \(n, n\) array"),
        (lambda t: np.eye(1 if t < 1.0 else 2), False, r"A must return .* shape \(1, 1\)"),
        (lambda t: [[float(t)]], True, r"A: the coefficient function raised.*\(7, 1, 1\)"),
        (lambda t: [[-0.1]], True, r"A must return .* shape \(7, 1, 1\)"),
        (lambda t: [[np.cos(t)]], True, r"A must return .* shape \(7, 1, 1\)"),
    ],
    ids=["str", "str-matrix", "ragged", "shape-changes", "not-vectorized", "nn", "1-1-s"],
)
def test_malformed_callable_names_its_role_and_shape(func, vectorized, match):
    with pytest.raises(FloquetInputError, match=match):
        P.from_first_order(func, T, vectorized=vectorized)


def test_shape_change_between_the_construction_samples_is_caught_when_evaluated():
    system = P.from_first_order(lambda t: np.eye(2 if 1.0 < t < 1.01 else 1), T)
    with pytest.raises(FloquetInputError, match=r"A must return .* \(1, 1\) at t = 1.005"):
        system.state_matrix(1.005)


def test_callable_that_raises_is_wrapped_with_its_cause():
    def damping(t):
        return {"a": 1}["b"]

    with pytest.raises(
        FloquetInputError, match="damping: the coefficient function raised KeyError"
    ):
        P.from_second_order(np.eye(1), damping, [[1.0]], T)
    try:
        P.from_second_order(np.eye(1), damping, [[1.0]], T)
    except FloquetInputError as err:
        assert isinstance(err.__cause__, KeyError)


@pytest.mark.parametrize("vectorized", ["yes", 1, None, np.array([True])])
def test_vectorized_must_be_a_bool(vectorized):
    with pytest.raises(FloquetInputError, match="vectorized must be True or False"):
        P.from_first_order([[-0.1]], T, vectorized=vectorized)


def test_vectorized_numpy_bool_is_accepted():
    system = P.from_first_order(
        lambda t: np.full((*np.shape(t), 1, 1), -0.1), T, vectorized=np.True_
    )
    np.testing.assert_array_equal(
        system.state_matrix(np.array([0.5, 1.5])), np.full((2, 1, 1), -0.1)
    )


# --------------------------------------------------------------- 4. emptiness
def test_empty_first_order_system_is_refused():
    with pytest.raises(FloquetInputError, match=r"A must be a square .*n ≥ 1"):
        P.from_first_order(np.zeros((0, 0)), T)


def test_empty_second_order_system_is_refused():
    with pytest.raises(FloquetInputError, match=r"mass must be a square .*n ≥ 1"):
        P.from_second_order(np.zeros((0, 0)), np.zeros((0, 0)), np.zeros((0, 0)), T)


def test_empty_callable_is_refused():
    with pytest.raises(FloquetInputError, match=r"A must be a square .*n ≥ 1"):
        P.from_first_order(lambda t: np.zeros((0, 0)), T)


@pytest.mark.parametrize("shape", [(0, 1, 1), (1, 0, 0), (1, 1, 0), (2, 0, 1)])
def test_empty_fourier_series_is_refused(shape):
    with pytest.raises(FloquetInputError, match="at least the constant term"):
        FourierSeries(cos=np.zeros(shape), sin=np.zeros(shape), period=T)


def test_fourier_series_from_no_samples_is_refused():
    with pytest.raises(FloquetInputError, match="N ≥ 1"):
        FourierSeries.from_samples(np.zeros((0, 1, 1)), T)


# ------------------------------------------------------------------ 5. period
@pytest.mark.parametrize("period", ["6.28", b"6.28", True, np.True_, None, "x", 1j, np.array([T])])
def test_period_of_wrong_type_is_refused(period):
    with pytest.raises(FloquetInputError, match=r"^period must be a real number"):
        P.from_first_order([[-0.1]], period)
    with pytest.raises(FloquetInputError, match=r"^period must be a real number"):
        P.from_second_order(np.eye(1), [[0.2]], [[1.0]], period)
    with pytest.raises(FloquetInputError, match=r"^Fourier series period must be a real number"):
        FourierSeries(cos=np.ones((1, 1, 1)), sin=np.zeros((1, 1, 1)), period=period)


@pytest.mark.parametrize("period", [T, 6, np.float64(T), np.float32(6.0), np.int64(6)])
def test_period_as_python_or_numpy_number_is_accepted(period):
    system = P.from_first_order([[-0.1]], period)
    series = FourierSeries(cos=np.ones((1, 1, 1)), sin=np.zeros((1, 1, 1)), period=period)
    assert type(system.period) is float and type(series.period) is float
    assert system.period == float(period) == series.period


def test_from_fourier_accepts_a_constant_list_like_the_other_entry_points():
    damping = FourierSeries.constant([[0.2]], T)
    stiffness = _series({0: 1.0, 1: 0.3})
    from_lists = P.from_fourier(T, damping=[[0.2]], stiffness=[[1.0]])
    reference = P.from_second_order(np.eye(1), damping, [[1.0]], T)
    for t in (0.0, 1.3):
        np.testing.assert_array_equal(from_lists.state_matrix(t), reference.state_matrix(t))
    mixed = P.from_fourier(T, mass=[[2.0]], damping=[[0.2]], stiffness=stiffness)
    assert mixed.is_fourier and mixed.repeats == 1
    np.testing.assert_allclose(mixed.state_matrix(0.0), [[0.0, 1.0], [-0.65, -0.1]], atol=1e-15)
    assert P.from_fourier(T, A=[[-0.1]]).state_matrix(0.0)[0, 0] == -0.1


@pytest.mark.parametrize("role", ["A", "damping", "stiffness"])
def test_from_fourier_refuses_a_callable(role):
    kwargs = {"A": {"A": lambda t: [[-0.1]]}}.get(
        role, {"damping": [[0.2]], "stiffness": [[1.0]], role: lambda t: [[0.1]]}
    )
    with pytest.raises(FloquetInputError, match=f"from_fourier: {role} must be a FourierSeries"):
        P.from_fourier(T, **kwargs)


# ------------------------------------------- 6. non-finite between the samples
def _nan_between_samples(value: float):
    # NaN only on (1.5, 1.6): none of the 7 construction samples (multiples of π/3).
    return lambda t: [[np.nan if 1.5 < t < 1.6 else value]]


def _reported_time(err: FloquetInputError) -> float:
    found = re.search(r"non-finite values at t = ([-+0-9.e]+)", str(err))
    assert found, str(err)
    return float(found.group(1))


def test_nan_between_samples_is_accepted_at_construction_but_trace_integral_refuses():
    system = P.from_first_order(_nan_between_samples(-0.1), T)
    with pytest.raises(FloquetInputError, match="A returned non-finite values") as info:
        system.trace_integral()
    assert 1.5 < _reported_time(info.value) < 1.6


@pytest.mark.parametrize("method", sorted(METHODS))
def test_every_method_reports_nan_between_samples(method):
    first = P.from_first_order(_nan_between_samples(-0.1), T)
    second = P.from_second_order(np.eye(1), _nan_between_samples(0.2), [[1.0]], T)
    for system, role in ((first, "A"), (second, "damping")):
        if method == "cheb-direct" and system.order == 1:
            with pytest.raises(FloquetInputError, match="second-order"):
                floquet(system, method)
            continue
        if method == "hill":  # refuses callables before sampling any
            with pytest.raises(FloquetInputError, match="Fourier-series coefficients"):
                floquet(system, method)
            continue
        with pytest.raises(FloquetInputError, match=f"{role} returned non-finite") as info:
            floquet(system, method)
        assert 1.5 < _reported_time(info.value) < 1.6
