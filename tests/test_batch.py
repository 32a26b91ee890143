"""The vectorized single-blade path: same physics as the one-point path, point by point.

Independent values: the scalar trim and Fourier series of rotorstab.model (another
code path), and DOP853 at rtol 1e-13 for the exponents.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rotorstab import floquet
from rotorstab.floquet.batch import direct_fourier_batch
from rotorstab.model import RotorParameters, blade_matrices, build_system, trim
from rotorstab.model.batch import ParameterStack, blade_series_batch, trim_batch
from rotorstab.sweep.batch import evaluate_items
from rotorstab.sweep.point import PARAMETER_COLUMNS, evaluate_point_full


def _points(n: int, hinge: str, seed: int) -> list[RotorParameters]:
    rng = np.random.default_rng(seed)
    return [
        RotorParameters(p=float(p), omega_zeta=float(w), mu=float(m), hinge=hinge, cd0=float(c))
        for p, w, m, c in zip(
            rng.uniform(1.0, 1.5, n),
            rng.uniform(0.2, 2.0, n),
            rng.choice([0.0, 0.2, 0.4, 0.7, 0.9], n),
            rng.uniform(0.0, 0.02, n),
            strict=True,
        )
    ]


@pytest.mark.parametrize("hinge", ["flap-lag", "lag-flap"])
def test_batch_trim_is_the_scalar_trim_bit_for_bit(hinge):
    points = _points(40, hinge, 1)
    batch = trim_batch(ParameterStack.from_parameters(points))
    scalar = np.array([trim(p).unknowns for p in points])
    assert batch.converged.all()
    assert np.array_equal(batch.unknowns, scalar)
    assert np.all(batch.residual < 1e-12)


@pytest.mark.parametrize("hinge", ["flap-lag", "lag-flap"])
def test_batch_series_equal_scalar_series(hinge):
    points = _points(20, hinge, 2)
    stack = ParameterStack.from_parameters(points)
    series = blade_series_batch(stack, trim_batch(stack))
    assert series.valid.all()
    psi = np.linspace(0.0, 2 * math.pi, 11)
    k = np.arange(4)
    cos, sin = np.cos(np.multiply.outer(psi, k)), np.sin(np.multiply.outer(psi, k))
    for j, params in enumerate(points):
        C, K = blade_matrices(params, trim(params))
        Cb = np.einsum("nk,kab->nab", cos, series.damping_cos[j]) + np.einsum(
            "nk,kab->nab", sin, series.damping_sin[j]
        )
        Kb = np.einsum("nk,kab->nab", cos, series.stiffness_cos[j]) + np.einsum(
            "nk,kab->nab", sin, series.stiffness_sin[j]
        )
        np.testing.assert_allclose(Cb, C(psi), atol=1e-13)
        np.testing.assert_allclose(Kb, K(psi), atol=1e-13)


@pytest.mark.parametrize("tol", [1e-6, 1e-8, 1e-10])
def test_batch_exponents_meet_tol_against_dop853(tol):
    points = _points(24, "flap-lag", 3)
    stack = ParameterStack.from_parameters(points)
    s = blade_series_batch(stack, trim_batch(stack))
    result = direct_fourier_batch(
        (s.damping_cos, s.damping_sin), (s.stiffness_cos, s.stiffness_sin), 2 * math.pi, tol
    )
    assert result.ok.all()
    for j, params in enumerate(points):
        system = build_system(params, trim(params))
        ref = floquet(system, "dop853", tol=1e-11, rtol=1e-13, atol=1e-13)
        assert abs(result.max_real_exponent[j] - ref.max_real_exponent) <= tol
        # Every exponent, not just the largest (sorted the same way).
        assert (
            np.max(np.abs(np.sort(result.exponents[j].real) - np.sort(ref.exponents.real))) <= tol
        )
        assert result.liouville[j] < 1e-6


def test_rows_do_not_depend_on_batch_mates():
    grid = [
        {**RotorParameters(p=p, omega_zeta=w, mu=0.4).as_dict()}
        for p in (1.0, 1.2, 1.4)
        for w in (0.5, 1.2, 1.9)
    ]
    items = list(enumerate(grid))
    whole = evaluate_items(items, "cheb", 1e-9, {}, False)
    pieces = evaluate_items(items[:2], "cheb", 1e-9, {}, False) + evaluate_items(
        items[2:], "cheb", 1e-9, {}, False
    )
    alone = [evaluate_items([item], "cheb", 1e-9, {}, False)[0] for item in items]
    assert whole == pieces == alone


def test_batch_rows_agree_with_the_one_point_path():
    grid = [
        RotorParameters(p=p, omega_zeta=w, mu=mu, hinge=h).as_dict()
        for p, w, mu, h in [
            (1.1, 0.7, 0.3, "flap-lag"),
            (1.3, 1.3, 0.0, "lag-flap"),
            (1.2, 1.5, 0.9, "flap-lag"),
        ]
    ]
    tol = 1e-9
    batch = evaluate_items(list(enumerate(grid)), "cheb", tol, {}, False)
    for i, point in enumerate(grid):
        row, exps = evaluate_point_full({**point, "index": i}, "cheb", tol, {}, False)
        got = batch[i]["row"]
        assert list(got) == list(row)  # the same columns in the same order
        for key in ("index", *PARAMETER_COLUMNS, "method", "reason", "critical_mode"):
            assert got[key] == row[key]
        for key in ("theta0", "theta1c", "theta1s", "beta0", "zeta0", "lambda", "trim_residual"):
            assert got[key] == row[key]  # the same trim, bit for bit
        assert abs(got["max_real_exponent"] - row["max_real_exponent"]) <= 2 * tol
        assert got["status"] == row["status"] and got["stable"] == row["stable"]
        assert len(batch[i]["exponents"]) == len(exps) == 4


def test_points_the_batch_cannot_take_fall_back_with_a_reason():
    # An integrator method and an out-of-range value both take the one-point path.
    good = RotorParameters().as_dict()
    bad = {**good, "mu": 1.5}
    entries = evaluate_items([(0, good), (1, bad)], "cheb", 1e-8, {}, False)
    assert entries[0]["row"]["status"] in ("ok", "unstable")
    assert entries[1]["row"]["status"] == "failed" and "mu" in entries[1]["row"]["reason"]
    rk = evaluate_items([(0, good)], "rk45", 1e-8, {}, False)[0]["row"]
    assert rk["method"] == "rk45" and "nfev" in rk["work"]


def test_a_batch_that_breaks_costs_no_point(monkeypatch):
    # Once, p = 1e300 made the batch's eigen-analysis raise, and the sweep lost every
    # point with it; a failing batch now hands each point to the one-point path.
    import rotorstab.sweep.batch as sweep_batch

    grid = [RotorParameters(p=p, mu=0.3).as_dict() for p in (1.0, 1.2)]
    items = list(enumerate(grid))
    normal = [entry["row"] for entry in evaluate_items(items, "cheb", 1e-9, {}, False)]

    def broken(*args, **kwargs):
        raise np.linalg.LinAlgError("Array must not contain infs or NaNs")

    monkeypatch.setattr(sweep_batch, "direct_fourier_batch", broken)
    rows = [entry["row"] for entry in evaluate_items(items, "cheb", 1e-9, {}, False)]
    for row, ref in zip(rows, normal, strict=True):
        assert row["status"] == ref["status"]
        assert abs(row["max_real_exponent"] - ref["max_real_exponent"]) <= 2e-9
