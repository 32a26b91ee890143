"""The batch engine's elastic-coupling path: finer azimuth rules where needed, exponents.

Independent values: the trim averages on a 64× finer azimuth rule, the scalar trim
and the scalar exact Fourier series (:func:`~rotorstab.model.perturbation.blade_series`,
which doubles its samples until the spectrum terminates), and DOP853 for the largest
exponent of rows whose first number of Chebyshev terms ignores the small harmonics.
"""

from __future__ import annotations

import numpy as np
import pytest

from rotorstab import floquet
from rotorstab.model import RotorParameters, build_system, trim
from rotorstab.model.batch import ParameterStack, _newton_batch, blade_series_batch, trim_batch
from rotorstab.model.perturbation import blade_series
from rotorstab.model.trim import ELASTIC_SAMPLES, trim_residual
from rotorstab.sweep.batch import evaluate_items

# p close to 1 and a stiff lag spring: Δ(θ) has a pole near the real θ axis, the
# springs' harmonics decay slowly, and 32 azimuths do not resolve the trim averages.
HARD = [
    RotorParameters(p=1.003, omega_zeta=w, mu=0.5, elastic_coupling=r)
    for w in (2.0, 3.0)
    for r in (0.1, 0.9)
]
EASY = RotorParameters(p=1.2, omega_zeta=0.8, mu=0.3, elastic_coupling=0.5)


def test_batch_trim_solves_again_on_a_finer_rule_where_the_check_fails():
    stack = ParameterStack.from_parameters([*HARD, EASY])
    result = trim_batch(stack)
    assert result.converged.all()
    # The first rule really was too coarse for the hard points (the refinement ran).
    first = _newton_batch(stack, result.inflow, 1e-12, 30, None)
    coarse = trim_residual(first.unknowns[:, None, :], stack.shaped(3),
                           result.inflow[:, None, None], 4 * ELASTIC_SAMPLES)  # fmt: skip
    assert np.all(np.abs(coarse[: len(HARD), 0]).max(axis=1) >= 1e-12)
    fine = trim_residual(result.unknowns[:, None, :], stack.shaped(3),
                         result.inflow[:, None, None], 64 * ELASTIC_SAMPLES)  # fmt: skip
    assert np.abs(fine).max() < 1e-12
    for j, params in enumerate([*HARD, EASY]):
        np.testing.assert_allclose(result.unknowns[j], trim(params).unknowns, rtol=1e-12,
                                   atol=1e-14)  # fmt: skip


def test_batch_series_resample_where_32_azimuths_do_not_resolve_them():
    points = [
        RotorParameters(p=1.05, omega_zeta=1.5, mu=0.3, elastic_coupling=0.5),
        RotorParameters(p=1.05, omega_zeta=1.8, mu=0.3, elastic_coupling=0.5),
        EASY,
    ]
    stack = ParameterStack.from_parameters(points)
    series = blade_series_batch(stack, trim_batch(stack))
    assert series.valid.all()
    assert series.stiffness_cos.shape[1] > 16  # more harmonics than 32 azimuths hold
    psi = np.array([0.3, 1.7, 4.1, 5.9])
    k = np.arange(series.stiffness_cos.shape[1])
    cos, sin = np.cos(np.multiply.outer(psi, k)), np.sin(np.multiply.outer(psi, k))
    for j, params in enumerate(points):
        _, damping, stiffness = blade_series(params, trim(params))
        for batch_cos, batch_sin, exact in (
            (series.stiffness_cos[j], series.stiffness_sin[j], stiffness),
            (series.damping_cos[j], series.damping_sin[j], damping),
        ):
            values = np.einsum("nk,kij->nij", cos, batch_cos) + np.einsum(
                "nk,kij->nij", sin, batch_sin
            )
            np.testing.assert_allclose(values, exact(psi), rtol=0, atol=1e-11)


@pytest.mark.parametrize(
    "point",
    [
        {"p": 1.05, "omega_zeta": 1.5, "mu": 0.3, "elastic_coupling": 0.5},
        {"p": 1.3, "omega_zeta": 0.9, "mu": 0.6, "elastic_coupling": 1.0},
        {"p": 1.5, "omega_zeta": 1.8, "mu": 0.3, "elastic_coupling": 0.5, "kp_beta": 0.5},
    ],
)
def test_elastic_batch_rows_meet_tol_against_dop853(point):
    tol = 1e-9
    params = RotorParameters(**point)
    (entry,) = evaluate_items([(0, params.as_dict())], "cheb", tol, {}, False)
    row = entry["row"]
    assert row["work"].startswith("subintervals=4;")  # the batch engine's row
    reference = floquet(build_system(params, trim(params)), "dop853", tol=1e-11, rtol=1e-13,
                        atol=1e-13)  # fmt: skip
    assert row["max_real_exponent"] == pytest.approx(reference.max_real_exponent, abs=tol)


def test_elastic_rows_do_not_depend_on_the_harmonics_of_batch_mates():
    # Points whose series end at different harmonics (9 … 22 here): padded to the
    # widest of the batch, a point's sums over harmonics would change by rounding
    # with its batch-mates.
    items = [
        (i, {"p": float(p), "omega_zeta": float(w), "mu": 0.3, "elastic_coupling": 0.5})
        for i, (p, w) in enumerate(
            (p, w) for p in np.linspace(1.05, 1.5, 4) for w in np.linspace(0.6, 2.0, 4)
        )
    ]
    whole = evaluate_items(items, "cheb", 1e-9, {}, False)
    alone = [evaluate_items([item], "cheb", 1e-9, {}, False)[0] for item in items]
    assert whole == alone
