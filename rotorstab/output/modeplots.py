"""exponents.png: the tracked modes of a sweep against its swept parameter.

Four panels share the modes (:func:`rotorstab.sweep.tracking.line_tracks`), one
colour per mode, labelled with its name: the real part ν, the resolved frequency
and the damping ratio −ν/|s| against the swept parameter (its fastest continuous key),
and a root locus, ν against frequency. The stability boundary is drawn in each:
ν = 0 (ζ = 0) across, and a dashed vertical line where the largest real part crosses
zero along the line. Each combination of the other swept keys is one line style.
Like Kaza & Kvaternik (1979) Fig. 6, with the modes named.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.lines import Line2D

from rotorstab.output.plots import (
    _colors,
    _footer,
    _label_values,
    _mark_stability,
    _new_figure,
    _save,
    axis_label,
    plot_exponents,
    title_lines,
)
from rotorstab.sweep.tracking import LineTracks, line_tracks

__all__ = ["plot_modes", "zero_crossings"]

_STYLES = ("-", "--", ":", "-.")
_MAX_SERIES = 8


def zero_crossings(x: np.ndarray, y: np.ndarray) -> list[float]:
    """Where y(x) crosses zero, by linear interpolation between grid points."""
    out = []
    good = np.isfinite(y)
    xs, ys = x[good], y[good]
    for k in range(len(xs) - 1):
        a, b = ys[k], ys[k + 1]
        if a == 0.0:
            out.append(float(xs[k]))
        elif a * b < 0.0:
            out.append(float(xs[k] + (xs[k + 1] - xs[k]) * a / (a - b)))
    if len(ys) and ys[-1] == 0.0:
        out.append(float(xs[-1]))
    return out


def plot_modes(result: Any, path: str | os.PathLike[str]) -> Path:
    """Draw the tracked modes of a sweep (see the module docstring).

    Parameters
    ----------
    result : SweepResult
        A sweep with at least one swept parameter. Without a continuous swept key
        (only ``hinge`` swept) the exponents are drawn by
        :func:`rotorstab.output.plots.plot_exponents` instead.
    path : str or PathLike
        Destination (PNG, written atomically).

    Returns
    -------
    Path
    """
    lines = line_tracks(result)
    if not lines:
        return plot_exponents(result, path)
    key = lines[0].key
    labels = _mode_labels(lines)
    colors = dict(zip(labels, _colors(len(labels)), strict=True))

    fig = _new_figure(11.0, 8.0)
    axes = fig.subplots(2, 2)
    ax_nu, ax_freq, ax_zeta, ax_locus = axes[0, 0], axes[0, 1], axes[1, 0], axes[1, 1]
    nu_range, zeta_range = [0.0], [0.0]
    series_handles = []
    for n, line in enumerate(lines):
        style = _STYLES[n % len(_STYLES)]
        if line.fixed:
            series_handles.append(
                Line2D([], [], color="0.3", ls=style, label=_label_values(line.fixed))
            )
        for track in line.tracks:
            color = colors[_base(track.label)]
            x = np.array(track.x)
            nu = np.array(track.nu)
            freq = np.array(track.frequency)
            zeta = np.array(track.damping_ratio)
            marker = "o" if len(x) == 1 else None
            kw = {"color": color, "ls": style, "lw": 1.4, "marker": marker, "ms": 3}
            ax_nu.plot(x, nu, **kw)
            ax_freq.plot(x, freq, **kw)
            ax_zeta.plot(x, zeta, **kw)
            ax_locus.plot(freq, nu, **kw)
            ax_locus.plot(freq[:1], nu[:1], "o", color=color, ms=3.5, mfc="white")
            if n == 0 and np.isfinite(nu[-1]):  # the name at the end of the first line
                ax_nu.annotate(track.label, (x[-1], nu[-1]), xytext=(-3, 3),
                               textcoords="offset points", ha="right", va="bottom",
                               fontsize=7, color=color)  # fmt: skip
            nu_range += [float(np.nanmin(nu)), float(np.nanmax(nu))]
            if np.isfinite(zeta).any():
                zeta_range += [float(np.nanmin(zeta)), float(np.nanmax(zeta))]
        for crossing in zero_crossings(line.x, line.max_real):
            for ax in (ax_nu, ax_freq, ax_zeta):
                ax.axvline(crossing, color="tab:red", ls=(0, (4, 3)), lw=0.9)
        failed = line.x[~np.isfinite(line.max_real)]
        if failed.size:
            ax_nu.plot(failed, np.full(failed.size, 0.04), "x", color="0.25", ms=5,
                       transform=ax_nu.get_xaxis_transform())  # fmt: skip

    _mark_stability(ax_nu, min(nu_range), max(nu_range))
    _mark_stability(ax_locus, min(nu_range), max(nu_range))
    zeta_lo, zeta_hi = min(zeta_range), max(zeta_range)
    span = max(zeta_hi - zeta_lo, 1e-3)
    ax_zeta.set_ylim(zeta_lo - 0.08 * span, zeta_hi + 0.08 * span)
    ax_zeta.axhline(0.0, color="k", lw=0.9)
    ax_nu.set_ylabel("real part ν (per rev)")
    ax_freq.set_ylabel("frequency ω (per rev, resolved)")
    ax_zeta.set_ylabel("damping ratio −ν/|s|")
    ax_locus.set_ylabel("real part ν (per rev)")
    ax_locus.set_xlabel("frequency ω (per rev); ○ first point of the line")
    for ax in (ax_nu, ax_freq, ax_zeta):
        ax.set_xlabel(axis_label(key))
    for ax in axes.flat:
        ax.grid(True, lw=0.4, alpha=0.5)

    mode_handles = [Line2D([], [], color=colors[label], lw=2, label=label) for label in labels]
    boundary = Line2D([], [], color="tab:red", ls=(0, (4, 3)), lw=0.9, label="max ν = 0")
    if len(series_handles) > _MAX_SERIES:  # a legend of 58 line styles says nothing
        more = Line2D([], [], ls="", label=f"… {len(lines)} lines in all")
        series_handles = [*series_handles[:_MAX_SERIES], more]
    fig.legend(handles=[*mode_handles, boundary, *series_handles],
               loc="outside right center", fontsize=8)  # fmt: skip
    title, subtitle = title_lines(result.case, result.case.swept())
    fig.suptitle(f"{title}\n{subtitle}" if subtitle else title, fontsize=11)
    fig.text(0.995, 0.003, _footer(result), ha="right", va="bottom", fontsize=6, color="0.4")
    return _save(fig, path)


def _base(label: str) -> str:
    """A track's label without the number that tells apart two tracks of one name."""
    return label.split(" (", 1)[0]


def _mode_labels(lines: list[LineTracks]) -> list[str]:
    """The distinct mode names of all lines, least damped (largest ν) first."""
    best: dict[str, float] = {}
    for line in lines:
        for track in line.tracks:
            top = max((v for v in track.nu if math.isfinite(v)), default=-math.inf)
            name = _base(track.label)
            best[name] = max(best.get(name, -math.inf), top)
    return sorted(best, key=lambda name: -best[name])
