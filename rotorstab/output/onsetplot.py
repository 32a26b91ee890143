"""onset.png and onset.csv of ``rotorstab onset``.

With another continuous key swept, the figure is the critical value against it (e.g.
critical μ against ω_ζ), one marker colour per crossing mode, filled for
stable → unstable and open for the way back, one line style per combination of the
remaining swept keys (e.g. the hinge sequence). Otherwise it is max ν of the scan
against the varied key, one line per combination, with each crossing marked and
labelled with its mode and frequency.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.lines import Line2D

from rotorstab.output.csvfiles import write_csv
from rotorstab.output.plots import (
    _colors,
    _label_values,
    _mark_stability,
    _new_figure,
    _save,
    axis_label,
    title_lines,
)

__all__ = ["plot_onsets", "write_onsets"]

_STYLES = ("-", "--", ":", "-.")


def write_onsets(result: Any, out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write onset.csv and onset.png of an :class:`~rotorstab.sweep.onset.OnsetResult`."""
    from rotorstab.sweep.onset import onset_columns, onset_rows

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = write_csv(
        out / "onset.csv", onset_rows(result), onset_columns(result.others, result.key)
    )
    return [csv_path, plot_onsets(result, out / "onset.png")]


def _continuous(keys: list[str]) -> list[str]:
    from rotorstab.model import PARAMETERS

    return [k for k in keys if k in PARAMETERS and PARAMETERS[k].kind == "float"]


def plot_onsets(result: Any, path: str | os.PathLike[str]) -> Path:
    """Draw the onsets (see the module docstring); returns ``path``."""
    across = _continuous(result.others)
    fig = _new_figure(8.5, 6.0)
    ax = fig.subplots()
    if across:
        handles = _critical_values(ax, result, across[-1])
        ax.set_xlabel(axis_label(across[-1]))
        ax.set_ylabel(f"critical {axis_label(result.key)}")
        ax.set_ylim(result.low, result.high)
    else:
        handles = _scans(ax, result)
        ax.set_xlabel(axis_label(result.key))
        ax.set_ylabel("largest real part max ν (per rev)")
    ax.grid(True, lw=0.4, alpha=0.5)
    if handles:
        fig.legend(handles=handles, loc="outside right center", fontsize=8)
    shown = [result.key, *across[-1:]]
    title, subtitle = title_lines(result.case, shown)
    head = f"{title}: onset of instability in {axis_label(result.key)}"
    fig.suptitle(f"{head}\n{subtitle}" if subtitle else head, fontsize=11)
    return _save(fig, path)


def _critical_values(ax: Any, result: Any, x_key: str) -> list[Line2D]:
    series_keys = [k for k in result.others if k != x_key]
    modes = sorted({o.mode or "?" for o in result.onsets})
    colors = dict(zip(modes, _colors(len(modes)), strict=True))
    series: dict[tuple, list] = {}
    for o in result.onsets:
        series.setdefault(tuple(o.fixed[k] for k in series_keys), []).append(o)
    handles = [Line2D([], [], color=colors[m], marker="o", ls="", label=m) for m in modes]
    handles.append(Line2D([], [], color="0.3", marker="o", ls="", label="stable → unstable"))
    handles.append(
        Line2D([], [], color="0.3", marker="o", mfc="white", ls="", label="unstable → stable")
    )
    grid_x = sorted({float(fixed[x_key]) for fixed, _, _ in result.scans})
    for n, (values, members) in enumerate(series.items()):
        style = _STYLES[n % len(_STYLES)]
        label = _label_values(dict(zip(series_keys, values, strict=True)))
        if label:
            handles.append(Line2D([], [], color="0.3", ls=style, label=label))
        # The k-th crossing of one direction at each x, joined across x (a curve per
        # direction and rank): the onset curve and the curve of restabilization.
        for direction in sorted({o.direction for o in members}):
            by_x: dict[float, list] = {}
            for o in members:
                if o.direction == direction:
                    by_x.setdefault(float(o.fixed[x_key]), []).append(o)
            for k in range(max(len(v) for v in by_x.values())):
                # NaN at grid values without such a crossing: the curve breaks there.
                ys = [
                    sorted(by_x[x], key=lambda o: o.value)[k].value
                    if len(by_x.get(x, ())) > k
                    else math.nan
                    for x in grid_x
                ]
                ax.plot(grid_x, ys, color="0.5", ls=style, lw=1.0)
        for o in members:
            filled = o.direction.startswith("stable")
            color = colors[o.mode or "?"]
            ax.plot(o.fixed[x_key], o.value, "o", color=color, ms=4.5,
                    mfc=color if filled else "white")  # fmt: skip
    return handles


def _scans(ax: Any, result: Any) -> list[Line2D]:
    handles = []
    colors = _colors(max(1, len(result.scans)))
    low, high = [0.0], [0.0]
    for n, (fixed, x, nu) in enumerate(result.scans):
        label = _label_values(fixed) or None
        good = np.isfinite(nu)
        (line,) = ax.plot(x[good], nu[good], "o-", color=colors[n], ms=2.5, lw=1.2, label=label)
        if label:
            handles.append(line)
        if good.any():
            low.append(float(nu[good].min()))
            high.append(float(nu[good].max()))
        for o in result.onsets:
            if o.fixed != fixed:
                continue
            ax.plot(o.value, 0.0, "D", color=colors[n], ms=5)
            freq = "" if math.isnan(o.frequency) else f", ω = {o.frequency:.4g}"
            ax.annotate(f"{o.mode}{freq}\n{result.key} = {o.value:.6g}", (o.value, 0.0),
                        xytext=(4, 8), textcoords="offset points", fontsize=7)  # fmt: skip
    _mark_stability(ax, min(low), max(high))
    return handles
