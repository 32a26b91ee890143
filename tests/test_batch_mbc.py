"""The vectorized multi-blade path (full_mbc): the one-point path's rows, point by point.

Independent values: the scalar multi-blade series of rotorstab.model.multiblade (a
different code path: exact_series of sampled matrices), the one-point sweep path, and
the single blade, whose exponents the multi-blade system of identical uncoupled blades
must reproduce (its transition matrix is similar to the blades' block diagonal one).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import rotorstab.sweep.batch as sweep_batch
from rotorstab.model import RotorParameters, trim
from rotorstab.model.batch import ParameterStack, blade_series_batch, trim_batch
from rotorstab.model.mbc_batch import mbc_repeats, mbc_series_batch
from rotorstab.model.modes import degenerate_order
from rotorstab.model.multiblade import mbc_series
from rotorstab.sweep.batch import evaluate_items
from rotorstab.sweep.point import evaluate_point_full

TOL = 1e-8


def _no_scalar(monkeypatch):
    """Make a fallback to the one-point path fail the test (the batch must take all)."""

    def refuse(item, *args):
        raise AssertionError(f"point {item[0]} fell back to the one-point path")

    monkeypatch.setattr(sweep_batch, "_scalar", refuse)


def _batch_matches_one_call(monkeypatch, points):
    """The batch (no fallback allowed) gives each point the one-point path's row."""
    _no_scalar(monkeypatch)
    entries = evaluate_items(list(enumerate(points)), "cheb", TOL, {}, True)
    monkeypatch.undo()
    for point, entry in zip(points, entries, strict=True):
        row, _ = evaluate_point_full(point, "cheb", TOL, {}, True)
        assert entry["row"]["status"] == row["status"]
        assert entry["row"]["critical_mode"] == row["critical_mode"]
        assert abs(entry["row"]["max_real_exponent"] - row["max_real_exponent"]) <= TOL


def _points(blades: int, mu: float, hinge: str, count: int, seed: int) -> list[dict]:
    rng = np.random.default_rng(seed)
    return [
        dict(blades=blades, p=float(p), omega_zeta=float(w), mu=mu, hinge=hinge)
        for p, w in zip(rng.uniform(1.0, 1.4, count), rng.uniform(0.4, 1.6, count), strict=True)
    ]


@pytest.mark.parametrize("blades", [2, 3, 4, 5])
@pytest.mark.parametrize("inertia", ["second-degree", "exact"])
@pytest.mark.parametrize("hinge", ["flap-lag", "lag-flap"])
def test_batch_mbc_series_equal_the_scalar_series(blades, inertia, hinge):
    params = [
        RotorParameters(blades=blades, mu=mu, p=1.15, omega_zeta=w, inertia=inertia, hinge=hinge)
        for mu in (0.0, 0.45)
        for w in (0.7, 1.3)
    ]
    stack = ParameterStack.from_parameters(params)
    series = mbc_series_batch(blade_series_batch(stack, trim_batch(stack)), blades)
    assert series.valid.all()
    assert series.repeats == mbc_repeats(blades)
    (cc, cs), (kc, ks) = series.full_period()
    psi = np.linspace(0.0, 2.0 * math.pi, 17)
    k = np.arange(cc.shape[1])
    cos, sin = np.cos(np.multiply.outer(psi, k)), np.sin(np.multiply.outer(psi, k))
    for j, p in enumerate(params):
        mass, damping, stiffness = mbc_series(p, trim(p))
        C, K = damping(psi), stiffness(psi)
        if mass is not None:  # the batch path carries M_NR⁻¹C_NR, M_NR⁻¹K_NR
            minv = np.linalg.inv(mass(psi))
            C, K = minv @ C, minv @ K
        Cb = np.einsum("nk,kab->nab", cos, cc[j]) + np.einsum("nk,kab->nab", sin, cs[j])
        Kb = np.einsum("nk,kab->nab", cos, kc[j]) + np.einsum("nk,kab->nab", sin, ks[j])
        np.testing.assert_allclose(Cb, C, atol=1e-12)
        np.testing.assert_allclose(Kb, K, atol=1e-12)


@pytest.mark.parametrize("blades", [2, 3, 4, 5])
@pytest.mark.parametrize("hinge", ["flap-lag", "lag-flap"])
@pytest.mark.parametrize("mu", [0.0, 0.4])
def test_batch_mbc_rows_agree_with_the_one_point_path(monkeypatch, blades, hinge, mu):
    points = _points(blades, mu, hinge, 3, seed=blades)
    items = list(enumerate(points))
    _no_scalar(monkeypatch)
    entries = evaluate_items(items, "cheb", TOL, {}, True)
    monkeypatch.undo()
    for (index, point), entry in zip(items, entries, strict=True):
        row, exponents = evaluate_point_full({**point, "index": index}, "cheb", TOL, {}, True)
        got = entry["row"]
        assert got["status"] == row["status"]
        assert got["stable"] == row["stable"]
        assert got["critical_mode"] == row["critical_mode"]
        assert abs(got["max_real_exponent"] - row["max_real_exponent"]) <= TOL
        assert abs(got["critical_frequency"] - row["critical_frequency"]) <= 1e-6
        for key in ("theta0", "theta1c", "theta1s", "beta0", "zeta0", "lambda"):
            assert got[key] == pytest.approx(row[key], abs=1e-12)
        assert len(entry["exponents"]) == len(exponents) == 4 * blades
        # Every exponent, and the same set of mode names.
        for a, b in zip(entry["exponents"], exponents, strict=True):
            assert abs(a[0] - b[0]) <= TOL and abs(a[2] - b[2]) <= 1e-7
        assert sorted(e[5] for e in entry["exponents"]) == sorted(e[5] for e in exponents)


@pytest.mark.parametrize("blades", [3, 4])
def test_batch_mbc_exponents_are_the_single_blades(monkeypatch, blades):
    """Identical uncoupled blades: each blade exponent b times (real parts)."""
    points = _points(blades, 0.5, "flap-lag", 3, seed=7)
    _no_scalar(monkeypatch)
    entries = evaluate_items(list(enumerate(points)), "cheb", TOL, {}, True)
    monkeypatch.undo()
    for point, entry in zip(points, entries, strict=True):
        _, blade = evaluate_point_full(point, "cheb", 1e-10, {}, False)
        mbc = sorted(e[0] for e in entry["exponents"])
        single = sorted(e[0] for e in blade for _ in range(blades))
        np.testing.assert_allclose(mbc, single, atol=TOL)


def test_exact_inertia_goes_through_the_batch(monkeypatch):
    points = [{**p, "inertia": "exact"} for p in _points(3, 0.3, "flap-lag", 2, seed=3)]
    _batch_matches_one_call(monkeypatch, points)


def test_batch_mbc_rows_do_not_depend_on_batch_mates():
    target = dict(blades=4, p=1.2, omega_zeta=0.65, mu=0.35)
    alone = evaluate_items([(5, target)], "cheb", TOL, {}, True)[0]
    mates = [
        (0, dict(blades=4, p=1.05, omega_zeta=1.4, mu=0.8)),
        (1, dict(blades=3, p=1.3, omega_zeta=0.5, mu=0.35)),
        (2, dict(blades=4, p=1.1, omega_zeta=0.9, mu=0.0)),
        (3, dict(blades=1, p=1.2, omega_zeta=0.65, mu=0.35)),
        (4, dict(blades=4, p=1.4, omega_zeta=0.3, mu=0.6, hinge="lag-flap")),
    ]
    mixed = evaluate_items([*mates, (5, target), *mates[:2]], "cheb", TOL, {}, True)[5]
    assert json.dumps(alone, sort_keys=True) == json.dumps(mixed, sort_keys=True)


def test_points_the_batch_cannot_take_fall_back_to_the_one_point_path():
    """A periodic trim is the scalar path's; its row is the one-point path's, bit for bit."""
    point = dict(blades=3, p=1.1, omega_zeta=0.7, mu=0.3, trim="moment-periodic")
    entry = evaluate_items([(0, point)], "cheb", TOL, {}, True)[0]
    row, exponents = evaluate_point_full({**point, "index": 0}, "cheb", TOL, {}, True)
    assert entry["row"] == row and entry["exponents"] == exponents


def test_degenerate_order_does_not_follow_the_input_order():
    """Equal multipliers (within rounding) come out in one order, however they came in."""
    lam = np.array([0.9 + 0.3j, 0.9 - 0.3j, 0.9 + 0.3j * (1 + 1e-13), 0.5, 0.9 - 0.3j])
    names = [
        "regressive lag",
        "regressive lag",
        "collective lag",
        "collective flap",
        "collective lag",
    ]
    rng = np.random.default_rng(0)
    results = set()
    for _ in range(10):
        perm = np.concatenate([rng.permutation([0, 1, 2, 4]), [3]])
        order = degenerate_order(lam[perm], [names[i] for i in perm])
        results.add(tuple(names[perm[i]] + str(lam[perm[i]].imag > 0) for i in order))
    assert len(results) == 1
    ((first, *_),) = results
    assert first == "collective lagTrue"
    # Distinct multipliers keep their order.
    assert degenerate_order(np.array([0.9, 0.5, 0.1 + 0.2j]), ["a", "b", "c"]) == [0, 1, 2]


@pytest.mark.parametrize(
    "options",
    [
        dict(precone=0.05),
        dict(kp_beta=0.2, kp_zeta=-0.1),
        dict(elastic_coupling=0.6),
        dict(inertia="exact", precone=0.03),
    ],
)
@pytest.mark.parametrize("blades", [3, 4])
def test_model_options_go_through_the_batch(monkeypatch, options, blades):
    """Precone, pitch-flap/lag coupling, elastic coupling, exact inertia: batched, same rows."""
    points = [dict(blades=blades, p=1.15, omega_zeta=w, mu=0.4, **options) for w in (0.7, 1.3)]
    _batch_matches_one_call(monkeypatch, points)
