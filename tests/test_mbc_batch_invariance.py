"""A multi-blade (full_mbc) row depends on its point alone, not on how points are batched.

The invariance asked of every sweep: the same rows, bit for bit, whatever the worker
count, which only changes how the points are grouped into batches. With elastic
coupling the blade series of a stack end at different harmonics; the multi-blade
series of each point must then be sampled and analysed with its own number of
harmonics, not the stack's.
"""

from __future__ import annotations

import numpy as np
import pytest

from rotorstab.model import RotorParameters
from rotorstab.model.batch import ParameterStack, blade_series_batch, trim_batch
from rotorstab.model.mbc_batch import mbc_series_batch
from rotorstab.sweep.batch import evaluate_items

TOL = 1e-8


def _grid(blades: int, **options) -> list[tuple[int, dict]]:
    return [
        (i, {"blades": blades, "p": float(p), "omega_zeta": float(w), "mu": 0.35, **options})
        for i, (p, w) in enumerate(
            (p, w) for p in np.linspace(1.05, 1.4, 3) for w in np.linspace(0.6, 1.6, 3)
        )
    ]


def _in_batches(items: list, size: int) -> list[dict]:
    return [
        entry
        for start in range(0, len(items), size)
        for entry in evaluate_items(items[start : start + size], "cheb", TOL, {}, True)
    ]


@pytest.mark.parametrize("blades", [3, 4])
@pytest.mark.parametrize("options", [{"elastic_coupling": 0.5}, {}])
def test_mbc_rows_do_not_depend_on_the_batch(blades, options):
    items = _grid(blades, **options)
    whole = evaluate_items(items, "cheb", TOL, {}, True)
    # The batch path took them (else the invariance would be the one-point path's).
    assert all(e["row"]["work"].startswith("subintervals=") for e in whole)
    assert _in_batches(items, 1) == whole
    assert _in_batches(items, 3) == whole


def test_elastic_blade_series_of_the_grid_end_at_different_harmonics():
    # The premise of the elastic case above: padded to the stack's widest, a point's
    # multi-blade series would be sampled on a grid its batch-mates set.
    points = [RotorParameters(**point) for _, point in _grid(3, elastic_coupling=0.5)]
    stack = ParameterStack.from_parameters(points)
    series = blade_series_batch(stack, trim_batch(stack))
    present = np.any(series.stiffness_cos != 0.0, axis=(2, 3)) | np.any(
        series.damping_cos != 0.0, axis=(2, 3)
    )
    last = present.shape[1] - np.argmax(present[:, ::-1], axis=1)
    assert len(set(last.tolist())) > 1


@pytest.mark.parametrize("blades", [3, 4])
def test_mbc_series_of_a_point_are_its_own(blades):
    # The multi-blade series themselves, alone and in the stack, bit for bit (up to
    # zero harmonics padding the shorter ones).
    points = [RotorParameters(**point) for _, point in _grid(blades, elastic_coupling=0.5)]
    stack = ParameterStack.from_parameters(points)
    whole = mbc_series_batch(blade_series_batch(stack, trim_batch(stack)), blades)
    for j in range(len(points)):
        one = ParameterStack.from_parameters([points[j]])
        alone = mbc_series_batch(blade_series_batch(one, trim_batch(one)), blades)
        for name in ("damping_cos", "damping_sin", "stiffness_cos", "stiffness_sin"):
            one_point, in_stack = getattr(alone, name)[0], getattr(whole, name)[j]
            width = max(len(one_point), len(in_stack))
            padded = [
                np.pad(a, [(0, width - len(a)), (0, 0), (0, 0)]) for a in (one_point, in_stack)
            ]
            assert np.array_equal(*padded), (j, name)
