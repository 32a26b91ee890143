"""How long a sweep will take, from timing a few of its points (before a large sweep).

:func:`estimate_seconds` computes a handful of points spread over the grid, the same
way the workers do, and scales their mean time by the number of points and workers.
It is a rough guide: the points' cost varies over the grid, the boundary refinement
comes on top, and worker processes rarely scale perfectly.
"""

from __future__ import annotations

import time

from rotorstab.sweep.batch import evaluate_items
from rotorstab.sweep.case import Case
from rotorstab.sweep.grid import grid_point

__all__ = ["LARGE_GRID", "estimate_seconds", "format_duration"]

#: A sweep with more points than this asks for confirmation (``--yes``) first.
LARGE_GRID = 10**6


def estimate_seconds(case: Case, workers: int, samples: int = 64) -> float:
    """Estimated wall time of the grid points of ``case`` on ``workers`` workers.

    Parameters
    ----------
    case : Case
        The sweep.
    workers : int
        Worker processes (at least 1).
    samples : int
        Points to time: the first, the last, and evenly spaced ones between, as one
        batch through the workers' own path (:func:`~rotorstab.sweep.batch.evaluate_items`,
        vectorized where the method allows), after one warm-up point so that one-time
        costs (imports, cached tables) are not charged to every point.

    Returns
    -------
    float
        Seconds (the boundary refinement not included).
    """
    total = case.num_points()
    count = max(1, min(samples, total))
    indices = sorted({round(k * (total - 1) / max(count - 1, 1)) for k in range(count)})
    args = (case.method, case.tol, dict(case.options), case.full_mbc)
    items = [(index, grid_point(case, index)) for index in indices]
    evaluate_items(items[:1], *args)  # warm-up
    started = time.perf_counter()
    evaluate_items(items, *args)
    per_point = (time.perf_counter() - started) / len(items)
    return per_point * total / max(workers, 1)


def format_duration(seconds: float) -> str:
    """``"42 s"``, ``"12 min"``, ``"3.4 hours"``, ``"5.1 days"``, ``"2.0 years"``."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 90 * 60:
        return f"{seconds / 60:.0f} min"
    if seconds < 48 * 3600:
        return f"{seconds / 3600:.1f} hours"
    if seconds < 365 * 86400:
        return f"{seconds / 86400:.1f} days"
    return f"{seconds / (365.25 * 86400):.1f} years"
