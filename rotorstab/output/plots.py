"""PNG figures of a sweep: the p–ω_ζ stability map, or exponents against one parameter.

- :func:`plot_boundary` draws the p–ω_ζ plane like Wu & Sinha (1994) Fig. 1 and Kaza &
  Kvaternik (1979) Figs. 4–5: lag frequency ω_ζ across, flap frequency p up, the
  unstable part of the grid shaded (the region where the largest real part of the
  exponents, interpolated on the grid, is positive) and the refined boundary curves
  max ν = 0 drawn over it, one labelled curve per value of the other swept parameters
  (e.g. "μ = 0.2"), one panel per hinge sequence / blade count when those vary.
- :func:`plot_exponents` draws the real parts of all exponents against the swept
  parameter, like Kaza & Kvaternik's (1979) Fig. 6 (lag damping against μ), with the
  stability line ν = 0.

Only the object-oriented API with the Agg canvas is used: no pyplot, no global state,
safe in worker threads and on machines without a display.
"""

from __future__ import annotations

import io
import math
import os
from collections.abc import Hashable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from rotorstab.floquet import APPROXIMATE_METHODS
from rotorstab.model.parameters import PARAMETERS
from rotorstab.output.atomic import atomic_write_bytes
from rotorstab.output.shading import shade

__all__ = ["SYMBOLS", "label_value", "plot_boundary", "plot_exponents", "title_lines"]

#: key -> (mathtext symbol, name, unit) for labels and titles. The symbols are the model's.
SYMBOLS: dict[str, tuple[str, str, str]] = {
    "blades": ("$b$", "blades", ""),
    "p": ("$p$", "flap frequency", "per rev"),
    "omega_zeta": (r"$\omega_\zeta$", "lag frequency", "per rev"),
    "mu": (r"$\mu$", "advance ratio", ""),
    "gamma": (r"$\gamma$", "Lock number", ""),
    "rpm": ("rpm", "rotor speed", "rev/min"),
    "ct_sigma": (r"$C_T/\sigma$", "thrust coefficient / solidity", ""),
    "sigma": (r"$\sigma$", "solidity", ""),
    "cd0": (r"$C_{d0}$", "profile drag coefficient", ""),
    "hinge": ("hinge", "hinge sequence", ""),
    "zeta_beta": (r"$\zeta_\beta$", "flap structural damping", "of critical"),
    "zeta_zeta": (r"$\zeta_\zeta$", "lag structural damping", "of critical"),
}

# Structural damping is zero in every seed case; a title saying so is noise.
_OMIT_WHEN_ZERO = ("zeta_beta", "zeta_zeta")
_DPI = 150
_UNSTABLE_ALPHA = 0.2


# ----------------------------------------------------------------------------- labels


def _symbol(key: str) -> str:
    if key not in SYMBOLS and key in PARAMETERS and PARAMETERS[key].symbol:
        return PARAMETERS[key].symbol  # the model options' symbols (K_Pβ, R, β_pc, …)
    return SYMBOLS.get(key, (key, key, ""))[0]


def axis_label(key: str) -> str:
    r"""Axis label "name symbol (unit)", e.g. ``lag frequency $\omega_\zeta$ (per rev)``."""
    symbol, name, unit = SYMBOLS.get(key, (key, key, ""))
    text = f"{name} {symbol}" if name != symbol else symbol
    return f"{text} ({unit})" if unit else text


def _format_number(value: Any) -> str:
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | float | np.number):
        return str(value)
    return f"{float(value):.6g}"


def label_value(key: str, value: Any) -> str:
    r"""``"μ = 0.2"``-style label of one parameter value (the hinge sequence by its name).

    Examples
    --------
    >>> print(label_value("mu", 0.2))
    $\mu$ = 0.2
    >>> label_value("hinge", "lag-flap")
    'lag-flap'
    """
    if key == "hinge":
        return str(value)
    if key == "blades":
        return f"{_format_number(value)} blade" + ("" if value == 1 else "s")
    return f"{_symbol(key)} = {_format_number(value)}"


def _label_values(values: Mapping[str, Any]) -> str:
    return ", ".join(label_value(k, v) for k, v in values.items())


def title_lines(case: Any, shown: Sequence[str]) -> tuple[str, str]:
    """Title and subtitle: the case name, and the fixed parameters not on the axes.

    Parameters
    ----------
    case : Case
        The sweep's case.
    shown : sequence of str
        Keys that the figure already shows (axes, legend, panels); left out.
    """
    fixed = {}
    for key, values in case.parameters.items():
        if key in shown or len(values) != 1:
            continue
        if getattr(case, "blade", None) is not None and key in ("p", "omega_zeta"):
            continue  # a blade case's p, ω_ζ follow its rpm: not fixed

        value = values[0]
        if key in _OMIT_WHEN_ZERO and value == 0:
            continue
        if key in PARAMETERS and key not in SYMBOLS and value == PARAMETERS[key].default:
            continue  # an option left off (or a control not given) is the baseline: noise
        fixed[key] = value
    return str(case.name), _label_values(fixed)


def _footer(result: Any) -> str:
    counts = result.counts
    parts = [f"{counts.get(k, 0)} {k}" for k in ("ok", "unstable", "failed", "suspect")]
    added = (getattr(result, "refinement", None) or {}).get("added", 0)
    refined = f" + {added} refined" if added else ""
    method = result.case.method
    if method in APPROXIMATE_METHODS:  # boundaries of the averaged system, not Floquet
        method += " (approximate: constant-coefficient average)"
    return (
        f"method {method}, tol {result.case.tol:g}; "
        f"{len(result.points)} grid points{refined}: " + ", ".join(parts)
    )


# ----------------------------------------------------------------------------- grouping


Table = dict[str, np.ndarray]


def _table(result: Any, keys: Sequence[str]) -> Table:
    """Per-point arrays (``index``, ``keys``, ``max_real_exponent``, ``status``).

    Arrays rather than a list of row dicts, so that a 10⁶-point map is plotted in a few
    tens of MB: from :meth:`SweepResult.columns`, else from one pass over the points.
    """
    columns = getattr(result, "columns", None)
    if callable(columns):
        return columns(list(dict.fromkeys(keys)))
    cols: dict[str, list[Any]] = {k: [] for k in ("index", *dict.fromkeys(keys), "status")}
    mre = []
    for row in result.points:
        for key, values in cols.items():
            values.append(row.get(key))
        value = row.get("max_real_exponent")
        mre.append(np.nan if value is None else float(value))
    out = {}
    for key, values in cols.items():
        array = np.empty(len(values), dtype=object)
        array[:] = values
        out[key] = array
    out["max_real_exponent"] = np.array(mre, dtype=float)
    return out


#: Points grouped per pass of :func:`_groups` (bounds its temporaries: sorting all of a
#: 10⁶-point map's values at once took ~60 MB beside the table).
_GROUP_CHUNK = 1 << 16


def _groups(table: Table, keys: Sequence[str], members: np.ndarray | None = None) -> dict:
    """Positions of the points (of ``members``) grouped by their values of ``keys``.

    Groups in first-appearance (grid) order; each maps the tuple of values (those of the
    group's first point) to an array of positions into the table.
    """
    if members is None:
        members = np.arange(len(table["max_real_exponent"]))
    if not keys or not members.size:
        return {(): members}
    columns = [table[key] for key in keys]
    codes = np.empty(members.size, dtype=np.int64)
    found: dict[tuple, int] = {}  # each group's values -> its number, in order of appearance
    for start in range(0, members.size, _GROUP_CHUNK):
        sel = members[start : start + _GROUP_CHUNK]
        local = np.zeros(sel.size, dtype=np.int64)
        for column in columns:
            uniques, inverse = np.unique(column[sel], return_inverse=True)
            local = local * len(uniques) + inverse.reshape(-1)
        distinct, first = np.unique(local, return_index=True)
        number = np.empty(distinct.size, dtype=np.int64)
        for k in np.argsort(first, kind="stable"):
            values = tuple(column[sel[first[k]]] for column in columns)
            number[k] = found.setdefault(values, len(found))
        codes[start : start + sel.size] = number[np.searchsorted(distinct, local)]
    return {values: members[codes == code] for values, code in found.items()}


def _extent(values: np.ndarray, members: np.ndarray) -> tuple[float, float]:
    """(min, max) of ``values[members]`` as floats, a chunk at a time (no 10⁶-point copies)."""
    lows, highs = [], []
    for start in range(0, members.size, _GROUP_CHUNK):
        part = values[members[start : start + _GROUP_CHUNK]].astype(float)
        lows.append(part.min())
        highs.append(part.max())
    return np.min(lows), np.max(highs)


def _plane_grid(table: Table, sel: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ω_ζ values, p values, Z) with Z[i, j] = max_real_exponent at (p_i, ω_j); NaN if missing.

    Built by lookup rather than reshape: the grid order puts p and ω_ζ before μ etc.,
    and a group may have holes (failed points).
    """
    p = table["p"][sel].astype(float)
    w = table["omega_zeta"][sel].astype(float)
    ps, ws = np.unique(p), np.unique(w)
    z = np.full((ps.size, ws.size), np.nan)
    z[np.searchsorted(ps, p), np.searchsorted(ws, w)] = table["max_real_exponent"][sel]
    return ws, ps, z


def _colors(n: int) -> list:
    # tab10 where it suffices (distinct, colour-blind friendlier than the old default);
    # viridis beyond ten series.
    from matplotlib import colormaps

    if n <= 10:
        return [colormaps["tab10"](i) for i in range(n)]
    return [colormaps["viridis"](x) for x in np.linspace(0.0, 0.9, n)]


def _new_figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), dpi=_DPI, layout="constrained")
    # Keep a strip at the bottom free for the footer (constrained layout ignores fig.text).
    fig.get_layout_engine().set(rect=(0.0, 0.03, 1.0, 0.97))
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: str | os.PathLike[str]) -> Path:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=_DPI)
    return atomic_write_bytes(path, buffer.getvalue())


def _panel_grid(n: int) -> tuple[int, int]:
    ncols = min(n, 3)
    return math.ceil(n / ncols), ncols


# ----------------------------------------------------------------------------- boundary


def plot_boundary(result: Any, path: str | os.PathLike[str]) -> Path:
    """Draw the stability map of ``result`` in its boundary plane to ``path`` (PNG).

    The plane is ``result.plane_axes`` = (y, x), default p up and ω_ζ across. The
    unstable regions are shaded from the refined boundary (``result.regions``: the
    unstable part of every refined cell, one :class:`~rotorstab.sweep.regions.PlaneRegions`
    per plane), and the refined curves drawn over them; a
    series without a curve is listed as stable everywhere (or unstable everywhere).
    With the hinge sequence as the only panel key, both sequences share one panel,
    flap-lag solid and lag-flap dashed, as in Kaza & Kvaternik (1979).

    Parameters
    ----------
    result : SweepResult
        A sweep with a boundary plane.
    path : str or PathLike
        Destination (written atomically).

    Returns
    -------
    Path
        ``path``.
    """
    case = result.case
    y_key, x_key = tuple(result.plane_axes or ("p", "omega_zeta"))
    panel_keys = list(result.panels)
    overlay = panel_keys == ["hinge"] and len(case.parameters["hinge"]) == 2
    if overlay:
        panel_keys = []
    series_keys = [k for k in case.swept() if k not in (x_key, y_key, *panel_keys)]
    table = _table(result, [x_key, y_key, *panel_keys, *series_keys])
    panels = _groups(table, panel_keys)
    color_keys = [k for k in series_keys if not (overlay and k == "hinge")]
    color_values = list(_groups(table, color_keys))
    colors = dict(zip(color_values, _colors(len(color_values)), strict=True))
    styles = {v: ("-" if i == 0 else "--") for i, v in enumerate(case.parameters["hinge"])}

    nrows, ncols = _panel_grid(len(panels))
    fig = _new_figure(2.2 + 5.2 * ncols, 1.0 + 4.6 * nrows)
    axes = fig.subplots(nrows, ncols, squeeze=False, sharex=True, sharey=True)
    for ax in axes.flat[len(panels) :]:
        ax.set_visible(False)

    legend: dict[str, Any] = {}
    plane = _Plane(x_key, y_key, series_keys, color_keys, colors, styles if overlay else {})
    for ax, (panel_value, panel_points) in zip(axes.flat, panels.items(), strict=False):
        panel = dict(zip(panel_keys, panel_value, strict=True))
        curves = [c for c in result.boundaries if _matches(c.fixed, panel)]
        regions = [r for r in getattr(result, "regions", []) if _matches(r.fixed, panel)]
        for handle in plane.draw(ax, table, panel_points, curves, regions):
            legend.setdefault(handle.get_label(), handle)  # the same series in every panel
        if panel:
            ax.set_title(_label_values(panel), fontsize=10)
        ax.tick_params(labelbottom=True, labelleft=True)  # every panel keeps its numbers
        limits = getattr(case, "limits", {}) or {}
        if x_key in limits:
            ax.set_xlim(*limits[x_key])
        if y_key in limits:
            ax.set_ylim(*limits[y_key])
    # One legend for the figure, outside the axes (inside, it hides part of the map),
    # centred beside them: at the top it ran into a long subtitle.
    fig.legend(handles=list(legend.values()), loc="outside right center", fontsize=8)

    for ax in axes.flat[: len(panels)]:
        ax.set_xlabel(axis_label(x_key))
        ax.set_ylabel(axis_label(y_key))

    title, subtitle = title_lines(case, [x_key, y_key, *case.swept()])
    fig.suptitle(f"{title}\n{subtitle}" if subtitle else title, fontsize=11)
    fig.text(0.995, 0.003, _footer(result), ha="right", va="bottom", fontsize=6, color="0.4")
    note = _refinement_note(result)
    if note:
        # Above the footer, in the strip kept free at the bottom.
        fig.text(0.995, 0.017, note, ha="right", va="bottom", fontsize=6, color="tab:red")
    return _save(fig, path)


def _matches(fixed: Mapping[str, Any], values: Mapping[str, Any]) -> bool:
    return all(fixed.get(k) == v for k, v in values.items())


def _refinement_note(result: Any) -> str:
    """The PNG's word on a refinement that stopped at its resolution limit or budget."""
    info = getattr(result, "refinement", {}) or {}
    if info.get("budget"):
        return "refinement stopped at its point budget: narrow bands may be missing"
    if info.get("limited"):
        return (
            f"refinement reached its resolution limit ({info.get('resolution', 0):g} of each "
            f"axis) in {info['limited']} cells: a band narrower could be missing there"
        )
    return ""


class _Plane:
    """How one panel of a boundary map is drawn (keys, colours, line styles)."""

    def __init__(
        self,
        x_key: str,
        y_key: str,
        series_keys: Sequence[str],
        color_keys: Sequence[str],
        colors: Mapping[Hashable, Any],
        styles: Mapping[Any, str],
    ) -> None:
        self.x_key, self.y_key = x_key, y_key
        self.series_keys, self.color_keys = list(series_keys), list(color_keys)
        self.colors, self.styles = colors, styles

    def draw(
        self,
        ax: Axes,
        table: Table,
        points: np.ndarray,
        curves: Sequence[Any],
        regions: Sequence[Any],
    ) -> list:
        """Shade, draw boundaries and marked points of one panel; the legend handles."""
        handles: list = []
        shaded = False
        for values, group in _groups(table, self.series_keys, points).items():
            these = dict(zip(self.series_keys, values, strict=True))
            color = self.colors[tuple(these[k] for k in self.color_keys)]
            style = self.styles.get(these.get("hinge"), "-")
            mine = [c for c in curves if _matches(c.fixed, these)]
            patches = [r for r in regions if _matches(r.fixed, these)]
            nu = table["max_real_exponent"][group]
            if patches:  # each plane's polygons (compact arrays), paths made as drawn
                shade(ax, patches, color, _UNSTABLE_ALPHA)
                shaded = True
            elif not regions and np.nanmax(nu, initial=-np.inf) > 0:
                shaded |= self._grid_shading(ax, table, group, color)
            for curve in mine:
                ax.plot(np.asarray(curve.x), np.asarray(curve.y), color=color, lw=1.8,
                        ls=style, zorder=3)  # fmt: skip
            label = _label_values(these) or "boundary max ν = 0"
            if mine:
                handles.append(Line2D([], [], color=color, lw=1.8, ls=style, label=label))
            elif np.isfinite(nu).any():
                verdict = "unstable" if np.nanmin(nu) >= 0 else "stable"
                if verdict == "stable" and np.nanmax(nu) >= 0:
                    verdict = "no refined boundary"
                text = f"{label}: {verdict}"
                if verdict != "no refined boundary":
                    text += " everywhere"
                handles.append(Line2D([], [], ls="", label=text))
        if shaded:
            handles.append(
                Patch(facecolor="0.5", alpha=_UNSTABLE_ALPHA * 1.5, label="unstable (shaded)")
            )
        for status, marker, color, size in (
            ("failed", "x", "0.15", 5),
            ("suspect", "D", "tab:orange", 5),
        ):
            sel = points[table["status"][points] == status]
            if sel.size:
                ax.plot(table[self.x_key][sel].astype(float), table[self.y_key][sel].astype(float),
                        marker, ls="", mfc="none", mec=color, color=color, ms=size, mew=1.2,
                        zorder=5)  # fmt: skip
                handles.append(Line2D([], [], ls="", marker=marker, mfc="none", mec=color,
                                      color=color, mew=1.2, label=status))  # fmt: skip
        if points.size:
            ax.set_xlim(*_extent(table[self.x_key], points))
            ax.set_ylim(*_extent(table[self.y_key], points))
        ax.grid(True, lw=0.4, alpha=0.5)
        return handles

    def _grid_shading(self, ax: Axes, table: Table, group: np.ndarray, color: Any) -> bool:
        """Without refined regions (a hand-built result): the grid's interpolated shading."""
        x = table[self.x_key][group].astype(float)
        y = table[self.y_key][group].astype(float)
        xs, ys = np.unique(x), np.unique(y)
        if xs.size < 2 or ys.size < 2:
            return False
        z = np.full((ys.size, xs.size), np.nan)
        z[np.searchsorted(ys, y), np.searchsorted(xs, x)] = table["max_real_exponent"][group]
        zmax = np.nanmax(z)
        ax.contourf(xs, ys, np.ma.masked_invalid(z), levels=[0.0, zmax], colors=[color],
                    alpha=_UNSTABLE_ALPHA, antialiased=True)  # fmt: skip
        return True


# ----------------------------------------------------------------------------- exponents


def _positions(values: Sequence[Any]) -> tuple[np.ndarray, list[str] | None]:
    """Numeric x positions for parameter values; categories (hinge) get 0, 1, 2 ... ."""
    try:
        return np.array([float(v) for v in values]), None
    except (TypeError, ValueError):
        categories = list(dict.fromkeys(values))
        return np.array([categories.index(v) for v in values], dtype=float), categories


def plot_exponents(result: Any, path: str | os.PathLike[str]) -> Path:
    """Draw the real parts of the exponents against the first swept parameter.

    The upper panel shows the real part of every exponent at every point; the lower one
    the largest (the least damped mode, the one that decides stability, as in Kaza &
    Kvaternik's (1979) Fig. 6), with ν = 0 marked and the unstable half-plane shaded.

    Parameters
    ----------
    result : SweepResult
        A sweep with at least one swept parameter.
    path : str or PathLike
        Destination (PNG, written atomically).

    Returns
    -------
    Path
        ``path``.
    """
    case = result.case
    swept = list(case.swept())
    if not swept:
        raise ValueError("nothing is swept: there is no parameter to plot the exponents against")
    x_key, series_keys = swept[0], swept[1:]
    table = _table(result, [x_key, *series_keys])
    series = _groups(table, series_keys)
    colors = dict(zip(series, _colors(len(series)), strict=True))
    x_all, categories = _positions(table[x_key])
    position_of = {int(index): k for k, index in enumerate(table["index"])}
    # The exponents as two arrays (point position, real part): one pass, no row list.
    ex_point, ex_real = [], []
    for r in result.exponents:
        real = r.get("real")
        if real is not None and math.isfinite(real) and int(r["index"]) in position_of:
            ex_point.append(position_of[int(r["index"])])
            ex_real.append(float(real))
    ex_point_a = np.array(ex_point, dtype=np.int64)
    ex_real_a = np.array(ex_real, dtype=float)
    mre = table["max_real_exponent"]

    fig = _new_figure(7.5, 7.0)
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=[3, 2])
    top_range, bottom_range = [0.0], [0.0]  # both panels always show nu = 0
    for values, group in series.items():
        color = colors[values]
        label = _label_values(dict(zip(series_keys, values, strict=True))) or None
        mine = np.isin(ex_point_a, group)
        if mine.any():
            reals = ex_real_a[mine]
            top.plot(x_all[ex_point_a[mine]], reals, ".", color=color, ms=3.5, label=label)
            top_range += [float(reals.min()), float(reals.max())]
        good = group[np.isfinite(mre[group])]
        if good.size:
            gx, gy = x_all[good], mre[good]
            order = np.argsort(gx, kind="stable")
            bottom.plot(gx[order], gy[order], "o-", color=color, ms=3, lw=1.4, label=label)
            bottom_range += [float(gy.min()), float(gy.max())]

    failed = np.flatnonzero(~np.isfinite(mre))
    if failed.size:
        # At the foot of the lower panel: failed points have no exponent to plot.
        fx = x_all[failed]
        bottom.plot(fx, np.full(fx.size, 0.04), "x", color="0.25", ms=5, mew=0.9,
                    transform=bottom.get_xaxis_transform(), label="failed")  # fmt: skip

    _mark_stability(top, min(top_range), max(top_range))
    _mark_stability(bottom, min(bottom_range), max(bottom_range))
    top.set_ylabel("real part of exponents ν (per rev)")
    bottom.set_ylabel("largest real part max ν (per rev)")
    bottom.set_xlabel(axis_label(x_key))
    if categories is not None:
        bottom.set_xticks(range(len(categories)), categories)
    for ax in (top, bottom):
        ax.grid(True, lw=0.4, alpha=0.5)
        handles, _labels = ax.get_legend_handles_labels()
        if handles:
            ax.legend(loc="best", fontsize=8, framealpha=0.9)

    title, subtitle = title_lines(case, swept)
    fig.suptitle(f"{title}\n{subtitle}" if subtitle else title, fontsize=11)
    fig.text(0.995, 0.003, _footer(result), ha="right", va="bottom", fontsize=6, color="0.4")
    return _save(fig, path)


def _mark_stability(ax: Axes, low: float, high: float) -> None:
    """Draw ν = 0 and shade ν > 0, with a margin so that the line is never on the frame."""
    span = max(high - low, 1e-3)
    top = high + 0.08 * span
    ax.set_ylim(low - 0.08 * span, top)
    ax.axhline(0.0, color="k", lw=0.9)
    ax.axhspan(0.0, top, color="tab:red", alpha=0.07, lw=0)
    ax.text(0.005, 0.0, " ν = 0 (stability boundary)", transform=ax.get_yaxis_transform(),
            va="bottom", ha="left", fontsize=7, color="0.2")  # fmt: skip
