"""RefinedPoints' flat arrays against plain dicts of what was recorded.

A refined point's index, journal offset, ν and lock-in distance are kept in arrays (a
tuple each took ~0.2 kB on a 10⁶-point map); what :meth:`lookup` and :meth:`offsets`
give must be what a dict of the recorded entries gives: the first entry of a point wins,
and the offsets of the used indices come back in index order.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rotorstab.sweep.refined import RefinedPoints, identity_key, point_identity

TOTAL = 1000


def _entry(index: int, p: float, nu: float | None, status: str = "ok") -> dict:
    row = {"p": p, "omega_zeta": 0.5, "mu": 0.2, "status": status, "max_real_exponent": nu}
    # One lightly damped pair at ±0.3 per rev: lock-in distance 0.2 (from ½ per rev).
    exponents = [[-1e-3, 0.3, 0, 0, 0, "", 0], [-1e-3, -0.3, 0, 0, 0, "", 0]]
    return {"index": index, "row": row, "exponents": exponents, "refined": True}


def test_lookup_and_offsets_match_a_dict_of_the_first_entries():
    rng = np.random.default_rng(11)
    refined = RefinedPoints(TOTAL)
    first: dict[bytes, tuple] = {}
    by_index: dict[int, int] = {}
    for k in range(200):
        p = float(rng.integers(0, 150)) / 100  # repeats: the same point journaled again
        index = TOTAL + int(rng.integers(0, 180))
        status = "failed" if k % 17 == 0 else "ok"
        nu = float(rng.normal())
        entry = _entry(index, p, nu, status)
        offset = 64 * k
        refined.record(entry, offset)
        key = identity_key(point_identity(entry["row"]))
        if key not in first:
            failed = status == "failed"  # no ν and no distance
            first[key] = (index, offset, math.nan if failed else nu, math.nan if failed else 0.2)
            by_index[index] = offset
    assert len(refined.known) == len(first)
    for key, expected in first.items():
        got = refined.lookup(key)
        assert got[:2] == expected[:2]
        for value, wanted in zip(got[2:], expected[2:], strict=True):
            assert value == pytest.approx(wanted, nan_ok=True, rel=1e-15)
    used = list(by_index)[::-1][:40]
    refined.used.extend(used)
    assert refined.offsets().tolist() == [by_index[i] for i in sorted(used)]
    refined.used.append(TOTAL + 500)  # never recorded
    with pytest.raises(KeyError):
        refined.offsets()
