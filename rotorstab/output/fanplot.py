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

__all__ = ["FREQUENCY_COLUMNS", "RIGID_COLUMNS", "format_modes", "plot_fan", "plot_path",
           "read_boundary", "rigid_equivalent", "write_frequencies", "write_rigid"]  # fmt: skip

#: Columns of frequencies.csv: one row per speed and mode.
FREQUENCY_COLUMNS = ("rpm", "mode", "type", "frequency_hz", "per_rev", "tracked")
#: Columns of rigid.csv: the equivalent rigid blade along the speeds.
RIGID_COLUMNS = ("rpm", "p", "omega_zeta", "gamma")
_DPI = 120


def write_frequencies(path: str | os.PathLike[str], data: FanData) -> Path:
    """Write frequencies.csv, one row per speed and mode.

    Columns: rpm, mode (1 = lowest at that speed), type, frequency_hz, per_rev (empty at
    0 rpm) and tracked: the mode's number in fan.png, which follows it by its shape
    from the first speed (numbered there in frequency order), so that where modes
    cross, ``mode`` and ``tracked`` differ.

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
        speed = rpm * math.pi / 30.0
        for rank, j in enumerate(np.argsort(data.omega[i], kind="stable")):
            omega = float(data.omega[i, j])
            rows.append({"rpm": float(rpm), "mode": rank + 1, "type": data.types[i][j],
                         "frequency_hz": omega / (2 * math.pi),
                         "per_rev": omega / speed if speed > 0 else "",
                         "tracked": int(j) + 1})  # fmt: skip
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


def write_rigid(path: str | os.PathLike[str], data: FanData, blade: Blade) -> Path:
    """Write rigid.csv: rpm, p, omega_zeta (per rev; empty where undefined) and gamma.

    The blade's path through the p–ω_ζ plane as the rotor speed varies (first tracked
    flap and lag modes); gamma is the blade's Lock number (empty without aerodynamics),
    the same at every speed.
    """
    p, omega_zeta = data.rigid()
    gamma = blade.lock_number()
    text = lambda v: "" if v is None or not math.isfinite(v) else float(v)  # noqa: E731
    rows = [{"rpm": float(r), "p": text(a), "omega_zeta": text(b), "gamma": text(gamma)}
            for r, a, b in zip(data.rpm, p, omega_zeta, strict=True)]  # fmt: skip
    return write_csv(path, rows, RIGID_COLUMNS)


def read_boundary(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """The curves of a sweep's boundary.csv: ``{curve label: array (n, 2) of (p, ω_ζ)}``.

    Raises
    ------
    ConfigError
        The file is missing or has no ``curve``, ``p`` and ``omega_zeta`` columns.
    """
    import csv

    from rotorstab.errors import ConfigError

    try:
        with open(path, newline="", encoding="utf-8") as handle:
            reader = csv.DictReader(handle)
            if not {"curve", "p", "omega_zeta"} <= set(reader.fieldnames or ()):
                raise ConfigError(
                    f"--map: {path}: not a boundary.csv (columns curve, p, omega_zeta)"
                )
            curves: dict[str, list] = {}
            for row in reader:
                others = [
                    f"{k}={v}" for k, v in row.items() if k not in ("curve", "p", "omega_zeta")
                ]
                label = ", ".join(others) or "boundary"
                curves.setdefault(f"{label}#{row['curve']}", []).append(
                    (float(row["p"]), float(row["omega_zeta"]))
                )
    except FileNotFoundError:
        raise ConfigError(
            f"--map: {path}: no such file; allowed: a sweep's boundary.csv or its folder"
        ) from None
    except (ValueError, KeyError) as exc:
        raise ConfigError(f"--map: {path}: unreadable boundary.csv ({exc})") from None
    return {k: np.array(v) for k, v in curves.items()}


def plot_path(
    path: str | os.PathLike[str],
    data: FanData,
    blade: Blade,
    boundary: dict[str, np.ndarray] | None = None,
) -> Path:
    """Write path.png: the blade's (p, ω_ζ) as rpm varies, over a map's boundary curves.

    Parameters
    ----------
    path : str or PathLike
    data : FanData
    blade : Blade
    boundary : dict, optional
        Curves of :func:`read_boundary` (stability boundaries, max ν = 0), drawn grey.

    Returns
    -------
    Path
    """
    fig = Figure(figsize=(6.0, 5.0), dpi=_DPI, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for k, curve in enumerate((boundary or {}).values()):
        ax.plot(curve[:, 0], curve[:, 1], color="0.45", lw=1.2,
                label="stability boundary (map)" if k == 0 else None)  # fmt: skip
    p, omega_zeta = data.rigid()
    ok = np.isfinite(p) & np.isfinite(omega_zeta)
    ax.plot(p[ok], omega_zeta[ok], "-o", color="tab:red", ms=3, lw=1.6, label=f"{blade.name}: rpm")
    for i in np.flatnonzero(ok)[:: max(1, int(ok.sum()) // 6)]:
        ax.annotate(f"{data.rpm[i]:g}", (p[i], omega_zeta[i]), fontsize=7,
                    xytext=(4, 4), textcoords="offset points")  # fmt: skip
    ax.set_xlabel("p (flap frequency, per rev)")
    ax.set_ylabel("ω_ζ (lag frequency, per rev)")
    gamma = blade.lock_number()
    extra = "" if gamma is None else f", γ = {gamma:.3g}"
    ax.set_title(f"{blade.name}: equivalent rigid blade over rotor speed{extra}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=_DPI)
    return atomic_write_bytes(path, buffer.getvalue())
