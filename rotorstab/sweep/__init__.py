"""Parameter sweeps: case files, grids, workers, the journal and stability boundaries.

Modules, one job each:

* :mod:`~rotorstab.sweep.case` — parse and validate case files (:class:`Case`).
* :mod:`~rotorstab.sweep.grid` — the grid points, in documented order.
* :mod:`~rotorstab.sweep.point` — one grid point → one row (trim, system, Floquet).
* :mod:`~rotorstab.sweep.workers` — batches on the joblib/loky pool.
* :mod:`~rotorstab.sweep.journal` — the resumable journal.
* :mod:`~rotorstab.sweep.folder` — the output folder: its check and the run lock.
* :mod:`~rotorstab.sweep.boundary` — refined boundaries in the p–ω_ζ plane.
* :mod:`~rotorstab.sweep.runner` — :func:`run_sweep`, tying them together.
"""

from __future__ import annotations

import importlib
from typing import Any

# Names are imported on first use (PEP 562): a sweep worker process imports only the
# modules its work needs (``rotorstab.sweep.batch``), not the case parser, contourpy or
# the runner — which shortens the start of every worker pool.
_EXPORTS = {
    "BoundaryCurve": "boundary",
    "Case": "case",
    "CaseError": "case",
    "default_output_dir": "case",
    "load_case": "case",
    "parse_case": "case",
    "grid_points": "grid",
    "JournalError": "journal",
    "LockError": "folder",
    "SweepError": "folder",
    "EXPONENT_COLUMNS": "runner",
    "POINT_COLUMNS": "runner",
    "SweepResult": "runner",
    "evaluate_point": "runner",
    "exponent_columns": "runner",
    "run_sweep": "runner",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    try:
        module = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module 'rotorstab.sweep' has no attribute {name!r}") from None
    return getattr(importlib.import_module(f"rotorstab.sweep.{module}"), name)


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])
