"""boundary.png: legends list what is drawn, panels keep their numbers, limits apply."""

from __future__ import annotations

import pytest

import rotorstab.output.plots as plots
from rotorstab.sweep.case import parse_case
from rotorstab.sweep.runner import run_sweep


@pytest.fixture
def figures(monkeypatch, tmp_path):
    """The figures plot_boundary builds (drawn, as when saved)."""
    made = []
    original = plots._save

    def keep(fig, path):
        made.append(fig)
        return original(fig, path)

    monkeypatch.setattr(plots, "_save", keep)
    return made


def _legend(fig) -> list[str]:
    return [t.get_text() for legend in fig.legends for t in legend.get_texts()]


def test_a_value_with_no_curve_is_listed_as_stable_everywhere(figures, tmp_path):
    case = parse_case(
        "name: calm\nparameters:\n  p: [1.0, 1.25, 1.5]\n  omega_zeta: [0.6, 0.75, 0.9]\n"
        "  mu: [0.0, 0.3]\nsolver: {method: cheb, tol: 1.0e-8}\n"
    )
    result = run_sweep(case, tmp_path / "run", workers=1)
    assert result.counts["unstable"] == 0 and result.boundaries == []
    plots.plot_boundary(result, tmp_path / "b.png")
    labels = _legend(figures[-1])
    assert labels == [r"$\mu$ = 0: stable everywhere", r"$\mu$ = 0.3: stable everywhere"]


def test_both_hinge_sequences_in_one_panel_with_user_limits_and_tick_labels(figures, tmp_path):
    case = parse_case(
        "name: hover\nparameters:\n  p: [1.0, 1.2, 1.4]\n  omega_zeta: [1.0, 1.2, 1.4]\n"
        "  mu: 0.0\n  hinge: [flap-lag, lag-flap]\nsolver: {method: cheb, tol: 1.0e-8}\n"
        "output: {limits: {omega_zeta: [1.05, 1.35]}}\n"
    )
    result = run_sweep(case, tmp_path / "run", workers=1)
    assert {c.fixed["hinge"] for c in result.boundaries} == {"flap-lag", "lag-flap"}
    plots.plot_boundary(result, tmp_path / "b.png")
    fig = figures[-1]
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert len(visible) == 1  # overlaid, not one panel per hinge
    ax = visible[0]
    assert ax.get_xlim() == (1.05, 1.35)
    styles = {line.get_linestyle() for line in ax.get_lines()}
    assert styles == {"-", "--"}
    labels = _legend(fig)
    assert labels[:2] == ["flap-lag", "lag-flap"] and "failed" not in labels
    assert all(t.get_text() for t in ax.get_xticklabels()) and ax.get_yticklabels()
