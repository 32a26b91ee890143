"""run.json: what was computed, by which code, how, and how it went.

The record is meant to let someone reproduce or audit a result folder without the
terminal session that made it: the case as resolved (every default filled in) and its
digest, the method and tolerance, the code version and git commit, the library versions
and platform, the outcome counts and timings.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import subprocess
import sys
from collections.abc import Sequence
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np

import rotorstab
from rotorstab.output.atomic import atomic_write_text

__all__ = ["git_commit", "library_versions", "provenance", "write_run_json"]

#: Libraries whose version can change a result or a file; recorded in run.json.
_LIBRARIES = ("numpy", "scipy", "joblib", "matplotlib", "pyyaml", "typer", "rich")


def git_commit() -> str | None:
    """HEAD commit of the git checkout rotorstab runs from, or None; never raises.

    Only a checkout whose top level holds *this* package counts: an installed copy that
    merely sits below some other repository must not report that repository's commit.
    """
    package_dir = Path(rotorstab.__file__).resolve().parent
    # GIT_OPTIONAL_LOCKS=0: a read-only query must not take the index lock that a
    # concurrent git command in the same tree might be holding.
    env = {**os.environ, "GIT_OPTIONAL_LOCKS": "0"}
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--show-toplevel", "HEAD"],
            cwd=package_dir,
            capture_output=True,
            text=True,
            timeout=5,
            env=env,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    lines = out.stdout.split()
    if out.returncode != 0 or len(lines) != 2:
        return None
    top, commit = lines
    try:
        if Path(top).resolve() != package_dir.parent:
            return None
    except OSError:
        return None
    return commit


def library_versions() -> dict[str, str | None]:
    """Versions of Python and of the libraries in :data:`_LIBRARIES` (None if absent)."""
    versions: dict[str, str | None] = {"python": platform.python_version()}
    for name in _LIBRARIES:
        try:
            versions[name] = version(name)
        except PackageNotFoundError:
            versions[name] = None
    return versions


def _jsonable(value: Any) -> Any:
    """Plain JSON types for numpy scalars/arrays, paths and tuples; NaN/inf become null."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return [_jsonable(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    if isinstance(value, Path):
        return str(value)
    return value


def _timestamp(moment: _dt.datetime) -> str:
    return moment.astimezone().isoformat(timespec="seconds")


def journal_size(result: Any) -> dict[str, Any] | None:
    """Size of the result's journal: ``bytes``, ``points`` and ``bytes_per_point``.

    ``points`` counts the grid and refined points of the result (the journal may hold
    a few more entries: points recomputed after a worker died). None without a journal.
    """
    store = getattr(result, "store", None)
    if store is None:
        return None
    try:
        size = os.stat(store.path).st_size
    except OSError:
        return None
    refined = getattr(result, "refined", None)
    points = len(result.points) + (len(refined.used) if refined is not None else 0)
    per_point = round(size / points, 1) if points else None
    return {"bytes": size, "points": points, "bytes_per_point": per_point}


def provenance(
    result: Any,
    *,
    command: Sequence[str],
    files: Sequence[str | os.PathLike[str]] = (),
    started: _dt.datetime | None = None,
    finished: _dt.datetime | None = None,
) -> dict[str, Any]:
    """The run.json record of a :class:`~rotorstab.sweep.runner.SweepResult`.

    Parameters
    ----------
    result : SweepResult
        The finished sweep.
    command : sequence of str
        The command line (``sys.argv`` or its equivalent).
    files : sequence of path
        Output files written next to run.json (names only are recorded).
    started, finished : datetime, optional
        Wall-clock start and end of the run. ``finished`` defaults to now, ``started``
        to ``finished`` less ``result.timings["total_s"]``.

    Returns
    -------
    dict
        JSON-able.
    """
    finished = finished or _dt.datetime.now(_dt.UTC)
    if started is None:
        total = float(result.timings.get("total_s", 0.0) or 0.0)
        started = finished - _dt.timedelta(seconds=total)
    case = result.case
    record = {
        "rotorstab_version": rotorstab.__version__,
        "git_commit": git_commit(),
        "command": list(command),
        "case_name": case.name,
        "case_source": case.source,
        "case": case.resolved(),
        "case_digest": case.digest(),
        "method": case.method,
        "tol": case.tol,
        "full_mbc": case.full_mbc,
        "swept": list(case.swept()),
        "n_points": len(result.points),
        "counts": dict(result.counts),
        "resumed": result.resumed,
        "cached": getattr(result, "cached", 0),
        "workers": result.workers,
        "backend": getattr(result, "backend", "loky"),
        "timings": dict(result.timings),
        "notes": list(getattr(result, "notes", [])),
        "refinement": dict(getattr(result, "refinement", {}) or {}),
        "journal": journal_size(result),
        "started": _timestamp(started),
        "finished": _timestamp(finished),
        "out_dir": str(result.out_dir),
        "files": [Path(f).name for f in files],
        "versions": library_versions(),
        "platform": {
            "system": platform.platform(),
            "machine": platform.machine(),
            "python_implementation": platform.python_implementation(),
            "executable": sys.executable,
            "cpu_count": os.cpu_count(),
        },
    }
    return _jsonable(record)


def write_run_json(path: str | os.PathLike[str], record: dict[str, Any]) -> Path:
    """Write ``record`` as indented JSON (strict: no NaN) to ``path``, atomically."""
    text = json.dumps(record, indent=2, allow_nan=False, ensure_ascii=False) + "\n"
    return atomic_write_text(path, text)
