"""Blade frequency outputs: ``frequencies.csv``, ``fan.png`` and the console table."""

from __future__ import annotations

import io
import math
import os
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from rotorstab.blade import Blade, FanData, Modes
from rotorstab.output.atomic import atomic_write_bytes
from rotorstab.output.csvfiles import write_csv

__all__ = ["FREQUENCY_COLUMNS", "format_modes", "plot_fan", "rigid_equivalent",
           "write_frequencies"]  # fmt: skip

#: Columns of frequencies.csv: one row per speed and tracked mode.
FREQUENCY_COLUMNS = ("rpm", "mode", "type", "frequency_hz", "per_rev")
_DPI = 120


def write_frequencies(path: str | os.PathLike[str], data: FanData) -> Path:
    """Write frequencies.csv, one row per speed and tracked mode.

    Columns: rpm, mode (tracked, numbered in frequency order at the first speed), type,
    frequency_hz and per_rev (empty at 0 rpm).

    Parameters
    ----------
    path : str or PathLike
    data : FanData

    Returns
    -------
    Path
    """
    rows = []
    for i, rpm in enumerate(data.rpm):
        for j, omega in enumerate(data.omega[i]):
            per_rev = omega / (rpm * math.pi / 30.0) if rpm > 0 else ""
            rows.append({"rpm": float(rpm), "mode": j + 1, "type": data.types[i][j],
                         "frequency_hz": float(omega / (2 * math.pi)),
                         "per_rev": per_rev if per_rev == "" else float(per_rev)})  # fmt: skip
    return write_csv(path, rows, FREQUENCY_COLUMNS)


_STYLE = {"flap": "-", "lag": "--", "torsion": "-.", "axial": ":"}


def plot_fan(path: str | os.PathLike[str], data: FanData, blade: Blade) -> Path:
    """Write fan.png: tracked frequencies (Hz) against rotor speed with the n/rev rays.

    Each tracked mode is one coloured curve, its line style the type it has at most
    speeds (flap solid, lag dashed, torsion dash-dot, axial dotted); grey rays are
    1/rev, 2/rev, … up to the highest frequency; the nominal speed is a vertical line.

    Parameters
    ----------
    path : str or PathLike
    data : FanData
    blade : Blade

    Returns
    -------
    Path
    """
    from matplotlib import colormaps

    fig = Figure(figsize=(7.0, 5.0), dpi=_DPI, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    hz = data.omega / (2 * np.pi)
    top = float(np.max(hz)) * 1.05 if hz.size else 1.0
    rpm_max = float(np.max(data.rpm)) if data.rpm.size else blade.rpm
    rpm_max = rpm_max if rpm_max > 0 else blade.rpm
    n_rays = int(min(40, math.ceil(top / (rpm_max / 60.0))))
    for n in range(1, n_rays + 1):
        ax.plot([0, rpm_max], [0, n * rpm_max / 60.0], color="0.75", lw=0.8, zorder=1)
        end = min(rpm_max, top * 60.0 / n)
        ax.text(end, n * end / 60.0, f"{n}P", color="0.5", fontsize=7, ha="left", va="bottom")
    cmap = colormaps["tab10"]
    for j in range(hz.shape[1]):
        kinds = [t[j] for t in data.types]
        kind = max(set(kinds), key=kinds.count)
        marker = "o" if len(data.rpm) == 1 else None
        ax.plot(data.rpm, hz[:, j], _STYLE[kind], color=cmap(j % 10), lw=1.6, marker=marker,
                label=f"{j + 1}: {kind}", zorder=3)  # fmt: skip
    ax.axvline(blade.rpm, color="k", lw=0.8, ls=":", zorder=2)
    ax.set_xlim(0, rpm_max * 1.02)
    ax.set_ylim(0, top)
    ax.set_xlabel("rotor speed (rpm)")
    ax.set_ylabel("natural frequency (Hz)")
    ax.set_title(f"{blade.name}: {blade.root_condition}, nominal {blade.rpm:g} rpm (dotted)")
    ax.legend(loc="upper left", fontsize=8, title="tracked mode", title_fontsize=8)
    ax.grid(alpha=0.3)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=_DPI)
    return atomic_write_bytes(path, buffer.getvalue())


def rigid_equivalent(modes: Modes) -> tuple[float | None, float | None]:
    """The rigid blade's (p, ω_ζ): first flap and first lag frequencies per rev."""
    flap, lag = modes.first("flap"), modes.first("lag")
    per_rev = modes.per_rev
    return (None if flap is None else float(per_rev[flap]),
            None if lag is None else float(per_rev[lag]))  # fmt: skip


def format_modes(modes: Modes, blade: Blade) -> str:
    """The console table at one speed, with the rigid-blade equivalents under it."""
    lines = [f"{blade.name}: {blade.root_condition}, {modes.rpm:g} rpm "
             f"(Ω = {modes.rpm * math.pi / 30:.6g} rad/s)",
             f"{'mode':>4}  {'type':<8}{'frequency_hz':>14}{'rad_per_s':>14}"
             f"{'per_rev':>12}"]  # fmt: skip
    for i, kind in enumerate(modes.types):
        lines.append(f"{i + 1:>4}  {kind:<8}{modes.hz[i]:>14.7g}{modes.omega[i]:>14.7g}"
                     f"{modes.per_rev[i]:>12.7g}")  # fmt: skip
    p, omega_zeta = rigid_equivalent(modes)
    text = lambda v: "n/a (no such mode among those computed)" if v is None else f"{v:.6g}"  # noqa: E731
    lines.append(
        f"equivalent rigid blade: p = {text(p)}, omega_zeta = {text(omega_zeta)} (per rev)"
    )
    gamma = blade.lock_number()
    if gamma is not None:
        lines.append(f"Lock number gamma = {gamma:.6g}")
    return "\n".join(lines) + "\n"
