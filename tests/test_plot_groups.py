"""The boundary map's grouping of points (plots._groups), chunked, against a plain loop.

The points are grouped a chunk at a time (a 10⁶-point map sorted at once took ~60 MB
beside the table); the groups, their order (first appearance) and their keys (the
values of the group's first point) must be those of grouping row by row.
"""

from __future__ import annotations

import numpy as np
import pytest

import rotorstab.output.plots as plots


def _plain(table, keys, members):
    groups: dict[tuple, list[int]] = {}
    for i in members.tolist():
        groups.setdefault(tuple(table[k][i] for k in keys), []).append(i)
    return groups


def _objects(values):
    array = np.empty(len(values), dtype=object)
    array[:] = list(values)
    return array


@pytest.mark.parametrize("chunk", [7, 64, 1 << 16])
def test_chunked_groups_are_those_of_a_plain_loop(monkeypatch, chunk):
    monkeypatch.setattr(plots, "_GROUP_CHUNK", chunk)
    rng = np.random.default_rng(5)
    n = 500
    mu = [0.0, 0.1, 0.25, 0.4]
    table = {
        "mu": _objects(rng.choice(mu, n).tolist()),
        "hinge": _objects(rng.choice(["flap-lag", "lag-flap"], n).tolist()),
        "blades": _objects(rng.integers(1, 4, n).tolist()),
        "max_real_exponent": rng.normal(size=n),
    }
    for keys in (["mu"], ["hinge", "mu"], ["blades", "hinge", "mu"]):
        for members in (None, np.sort(rng.choice(n, 300, replace=False))):
            got = plots._groups(table, keys, members)
            want = _plain(table, keys, np.arange(n) if members is None else members)
            assert list(got) == list(want)  # the same keys in the same order
            for key, positions in got.items():
                assert positions.tolist() == want[key]
    assert list(plots._groups(table, [])) == [()]
