"""What the point cache costs a point, beside what computing the point costs.

Side by side in one process, on the points of bench_sweep.py's map (single blade,
μ = 0.4, tol 1e-8, ``cheb``): the batch evaluator per point, and per point the cache's
key (the point and its hash), the lookup of a miss, the store of a computed batch
(one transaction), and a hit (key, lookup, decoding). A first run at a setting skips
the lookups (the cache knows it has no point of that setting); a new point of a grown
map pays key, lookup and store (its key is kept from the lookup). Run by hand:
``python benchmarks/bench_cache.py`` (about 20 s).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from rotorstab.sweep.batch import evaluate_items
from rotorstab.sweep.cache import PointCache, cached_batches
from rotorstab.sweep.case import parse_case
from rotorstab.sweep.lazygrid import Grid

CASE = """
name: bench-cache
parameters:
  p: {start: 0.8, stop: 1.6, num: 40}
  omega_zeta: {start: 0.5, stop: 2.0, num: 40}
  mu: 0.4
solver:
  method: cheb
  tol: 1.0e-8
"""
BATCH = 256


def main() -> None:
    case = parse_case(CASE, "bench-cache.yaml")
    grid = Grid(case)
    n = len(grid)
    args = (case.method, case.tol, dict(case.options), case.full_mbc)
    indices = np.arange(n, dtype=np.int64)

    def compute(wanted: np.ndarray):
        for start in range(0, len(wanted), BATCH):
            items = [(int(i), grid[int(i)]) for i in wanted[start : start + BATCH]]
            yield evaluate_items(items, *args)

    started = time.perf_counter()
    entries = [e for batch in compute(indices) for e in batch]
    point_s = (time.perf_counter() - started) / n

    with tempfile.TemporaryDirectory() as folder:
        with PointCache(Path(folder) / "c.sqlite", *args) as cache:
            started = time.perf_counter()
            keys = [cache.key(grid[i]) for i in range(n)]
            key_s = (time.perf_counter() - started) / n
            started = time.perf_counter()
            assert not cache.lookup(keys)
            miss_s = (time.perf_counter() - started) / n
            started = time.perf_counter()
            for start in range(0, n, BATCH):
                cache.store(
                    zip(keys[start : start + BATCH], entries[start : start + BATCH], strict=True)
                )
            store_s = (time.perf_counter() - started) / n
            started = time.perf_counter()
            reused = [e for batch in cached_batches(cache, indices, grid.__getitem__, compute)
                      for e in batch]  # fmt: skip
            hit_s = (time.perf_counter() - started) / n
            assert cache.hits == n and [e["row"] for e in reused] == [e["row"] for e in entries]
    print(f"{n} points; per point: compute {point_s * 1e3:.3f} ms")
    costs = (
        ("key (point + hash)", key_s),
        ("lookup (miss)", miss_s),
        ("store", store_s),
        ("first run: key + store", key_s + store_s),
        ("new point of a grown map", key_s + miss_s + store_s),
        ("hit (all of it)", hit_s),
    )
    for name, cost in costs:
        print(f"  {name:26s} {cost * 1e6:7.1f} µs = {cost / point_s:6.1%} of a point")


if __name__ == "__main__":
    main()
