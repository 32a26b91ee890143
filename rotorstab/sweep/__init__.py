"""Parameter sweeps: case files, grids, workers, the journal and stability boundaries.

Modules, one job each:

* :mod:`~rotorstab.sweep.case` — parse and validate case files (:class:`Case`).
* :mod:`~rotorstab.sweep.grid` — the grid points, in documented order.
* :mod:`~rotorstab.sweep.point` — one grid point → one row (trim, system, Floquet).
* :mod:`~rotorstab.sweep.workers` — batches on the joblib/loky pool.
* :mod:`~rotorstab.sweep.journal` — the resumable journal and the run lock.
* :mod:`~rotorstab.sweep.boundary` — refined boundaries in the p–ω_ζ plane.
* :mod:`~rotorstab.sweep.runner` — :func:`run_sweep`, tying them together.
"""

from __future__ import annotations

from rotorstab.sweep.boundary import BoundaryCurve
from rotorstab.sweep.case import Case, CaseError, default_output_dir, load_case, parse_case
from rotorstab.sweep.grid import grid_points
from rotorstab.sweep.journal import JournalError, LockError, SweepError
from rotorstab.sweep.runner import (
    EXPONENT_COLUMNS,
    POINT_COLUMNS,
    SweepResult,
    evaluate_point,
    exponent_columns,
    run_sweep,
)

__all__ = [
    "EXPONENT_COLUMNS",
    "POINT_COLUMNS",
    "BoundaryCurve",
    "Case",
    "CaseError",
    "JournalError",
    "LockError",
    "SweepError",
    "SweepResult",
    "default_output_dir",
    "evaluate_point",
    "exponent_columns",
    "grid_points",
    "load_case",
    "parse_case",
    "run_sweep",
]
