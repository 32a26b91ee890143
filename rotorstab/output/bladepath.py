"""path.png of a blade case: the blade's path through the p–ω_ζ plane, by stability.

A blade case (``blade:`` with ``parameters.rpm``, :mod:`rotorstab.sweep.blade_case`)
moves through the p–ω_ζ plane as the rotor speed varies. The figure draws that path
from every computed point (grid and refined), each segment coloured by the stability
of its two ends (green stable, red unstable, grey failed or mixed), the crossings of
max ν = 0 found along rpm as black diamonds, and rpm labels along the path, over the
stability boundaries of ``output.map`` (grey) when the case names one; one panel per
combination of the other swept keys (at most :data:`MAX_PANELS`).
"""

from __future__ import annotations

import itertools
import os
from pathlib import Path
from typing import Any

import numpy as np

from rotorstab.output.plots import (
    _footer,
    _label_values,
    _new_figure,
    _panel_grid,
    _save,
    axis_label,
)
from rotorstab.sweep.refined import point_rows

__all__ = ["MAX_PANELS", "plot_blade_path"]

#: Panels drawn at most (combinations of the other swept keys, in grid order).
MAX_PANELS = 6
_COLORS = {"stable": "tab:green", "unstable": "tab:red", "other": "0.6"}


def _state(row: dict[str, Any]) -> str:
    if row["status"] in ("ok", "unstable") and row["stable"] is not None:
        return "stable" if row["stable"] else "unstable"
    return "other"


def plot_blade_path(result: Any, path: str | os.PathLike[str]) -> Path:
    """Write path.png for a blade case's sweep.

    Parameters
    ----------
    result : SweepResult
        A finished sweep whose case has a ``blade`` (rows carry ``rpm``).
    path : str or PathLike

    Returns
    -------
    Path
    """
    case = result.case
    others = [k for k in case.swept() if k != "rpm"]
    lines: dict[tuple, list[dict[str, Any]]] = {}
    for row in point_rows(result):
        lines.setdefault(tuple(row[k] for k in others), []).append(row)
    combos = list(itertools.islice(lines, MAX_PANELS))
    nrows, ncols = _panel_grid(max(len(combos), 1))
    fig = _new_figure(max(5.2 * ncols, 6.8), 4.4 * nrows)
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False)).ravel()
    for ax, combo in zip(axes, combos, strict=False):
        for k, curve in enumerate(case.blade.map_curves.values()):  # output.map, under it
            ax.plot(curve[:, 0], curve[:, 1], color="0.45", lw=1.0,
                    label="stability boundary (output.map)" if k == 0 else None)  # fmt: skip
        rows = sorted(lines[combo], key=lambda r: r["rpm"])
        p = np.array([r["p"] for r in rows], dtype=float)
        wz = np.array([r["omega_zeta"] for r in rows], dtype=float)
        states = [_state(r) for r in rows]
        for i in range(len(rows) - 1):
            same = states[i] if states[i] == states[i + 1] else "other"
            ax.plot(p[i : i + 2], wz[i : i + 2], "-", color=_COLORS[same], lw=2.2)
        for state, color in _COLORS.items():
            hit = [i for i, s in enumerate(states) if s == state]
            label = {"other": "failed / mixed"}.get(state, state)
            if hit:
                ax.plot(p[hit], wz[hit], "o", color=color, ms=3.5, label=label)
        fixed = dict(zip(others, combo, strict=True))
        for crossing in result.crossings:
            if crossing.key == "rpm" and crossing.fixed == fixed:
                cp, cw = case.blade.rigid(crossing.value)
                ax.plot([cp], [cw], "D", color="k", ms=6, zorder=5)
                ax.annotate(f"ν = 0 at {crossing.value:.4g} rpm", (cp, cw), fontsize=7,
                            xytext=(5, -10), textcoords="offset points")  # fmt: skip
        grid = [i for i, r in enumerate(rows) if not r["refined"]]
        for i in grid[:: max(1, len(grid) // 6)] + grid[-1:]:
            ax.annotate(f"{rows[i]['rpm']:g}", (p[i], wz[i]), fontsize=7, color="0.3",
                        xytext=(4, 4), textcoords="offset points")  # fmt: skip
        ax.set_xlabel(axis_label("p"))
        ax.set_ylabel(axis_label("omega_zeta"))
        ax.set_title(_label_values(fixed) or "rpm labelled along the path", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes[len(combos) :]:
        ax.set_axis_off()
    blade = case.blade.blade
    gamma = f", γ = {case.blade.gamma:.3g} (blade)" if case.blade.gamma is not None else ""
    fig.suptitle(f"{case.name}: blade {blade.name} over rotor speed{gamma}", fontsize=11)
    more = (
        f"; {len(lines) - len(combos)} more combinations not drawn"
        if len(lines) > len(combos)
        else ""
    )
    fig.text(0.01, 0.005, _footer(result) + more, fontsize=7, color="0.35")
    return _save(fig, path)
