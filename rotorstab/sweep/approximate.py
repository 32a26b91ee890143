"""What a sweep with an approximate method (``averaged``) must say about its results.

The constant-coefficient approximation (Kaza & Kvaternik 1979) is no Floquet analysis:
its rows say ``approximate`` in their reason, carry no error estimate, and its
boundaries are those of the averaged system. It is meaningful in multi-blade
coordinates for b ≥ 3 (``full_mbc: true``); elsewhere the run goes ahead with a
warning.
"""

from __future__ import annotations

from typing import Any

from rotorstab.floquet import APPROXIMATE_METHODS

__all__ = ["APPROXIMATE_REASON", "approximation_notes", "is_approximate"]

#: The start of every approximate row's reason in points.csv.
APPROXIMATE_REASON = "approximate (constant-coefficient average, not a Floquet result)"


def is_approximate(method: str) -> bool:
    """True for a method that approximates the periodic system (no error estimate)."""
    return method in APPROXIMATE_METHODS


def approximation_notes(case: Any) -> list[str]:
    """Notes (and the warning) a sweep of ``case`` with an approximate method needs.

    Parameters
    ----------
    case : Case
        The sweep's case (its ``method``, ``full_mbc`` and ``parameters["blades"]``).
    """
    if not is_approximate(case.method):
        return []
    notes = [
        f"method {case.method!r} is the constant-coefficient approximation: exponents and "
        "stability boundaries are those of the period-averaged system (approximate, no "
        "error estimate), not Floquet results"
    ]
    few = sorted({int(b) for b in case.parameters.get("blades", (1,)) if int(b) < 3})
    if few or not case.full_mbc:
        where = f"b = {', '.join(map(str, few))}" if few else "full_mbc: false"
        notes.append(
            f"warning: {case.method!r} is meaningful only for b >= 3 blades in multi-blade "
            f"coordinates (full_mbc: true); with {where} the periodic terms do not shrink "
            "to higher harmonics, and averaging them away is a much cruder approximation"
        )
    return notes
