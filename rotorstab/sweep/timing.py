"""Repeatable timings of several functions measured side by side.

A busy machine makes one function look 10× slower than it is for a second at a time
(a new user saw bdf take 658.8 ms then 43.9 ms back to back). :func:`interleaved`
therefore times the functions of one comparison in rounds, each round running every
function once (in a rotated order, so no function always follows the same other), each
measurement long enough to beat the clock's resolution (several calls when one is
short). Load that comes and goes then falls on all functions alike, and the median
over the rounds is robust to a round disturbed by it; the spread over the rounds says
how noisy the machine was.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

__all__ = ["MIN_MEASUREMENT", "Timing", "interleaved"]

#: Shortest measurement (s): calls shorter than this are repeated within one.
MIN_MEASUREMENT = 0.01
#: Fewest and most rounds.
MIN_ROUNDS = 5
MAX_ROUNDS = 50


@dataclass(frozen=True)
class Timing:
    """Per-call times (s) of one function over the rounds.

    Attributes
    ----------
    median, low, high : float
        Median, fastest and slowest round (each round's time divided by its calls).
    runs : int
        Calls made (rounds × calls per measurement).
    """

    median: float
    low: float
    high: float
    runs: int

    @property
    def spread(self) -> float:
        """(slowest − fastest) / median over the rounds: the machine's noise."""
        return (self.high - self.low) / self.median if self.median > 0 else math.inf


def _calls_per_measurement(fn: Callable[[], object]) -> int:
    start = time.perf_counter()
    fn()
    once = time.perf_counter() - start
    return max(1, math.ceil(MIN_MEASUREMENT / max(once, 1e-9)))


def interleaved(
    fns: Sequence[Callable[[], object]],
    min_time: float,
    *,
    min_rounds: int = MIN_ROUNDS,
    max_rounds: int = MAX_ROUNDS,
) -> list[Timing]:
    """Time ``fns`` side by side in interleaved rounds.

    Parameters
    ----------
    fns : sequence of callables
        The functions (already warmed up: their first call is made here too, to choose
        the calls per measurement, and not counted).
    min_time : float
        Rounds continue (beyond ``min_rounds``, up to ``max_rounds``) until every
        function has been measured for at least this many seconds.
    min_rounds, max_rounds : int
        Bounds on the number of rounds.

    Returns
    -------
    list of Timing
        One per function, in order.
    """
    if not fns:
        return []
    calls = [_calls_per_measurement(fn) for fn in fns]
    samples: list[list[float]] = [[] for _ in fns]
    spent = [0.0] * len(fns)
    rounds = 0
    while rounds < min_rounds or (min(spent) < min_time and rounds < max_rounds):
        shift = rounds % len(fns)
        for k in [*range(shift, len(fns)), *range(shift)]:
            start = time.perf_counter()
            for _ in range(calls[k]):
                fns[k]()
            elapsed = time.perf_counter() - start
            samples[k].append(elapsed / calls[k])
            spent[k] += elapsed
        rounds += 1
    return [
        Timing(statistics.median(s), min(s), max(s), rounds * c)
        for s, c in zip(samples, calls, strict=True)
    ]
