"""Figures drawn beside the tables (rotorstab.output.beside): the same files, and a
child that fails is not trusted."""

from __future__ import annotations

import os

import pytest
from test_output_files import PLANE_CASE, synthetic_result

from rotorstab.output import write_outputs
from rotorstab.sweep import forkpool

pytestmark = pytest.mark.skipif(not forkpool.FORK_AVAILABLE, reason="needs a fork start")

COMMAND = ["rotorstab", "sweep", "case.yaml"]


def _files(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.name != "run.json"}


def test_figures_drawn_in_a_child_are_the_files_drawn_here(tmp_path):
    here = write_outputs(synthetic_result(PLANE_CASE, tmp_path / "here"), command=COMMAND)
    child = write_outputs(
        synthetic_result(PLANE_CASE, tmp_path / "child"), command=COMMAND, beside=True
    )
    assert [p.name for p in child] == [p.name for p in here]
    assert _files(tmp_path / "child") == _files(tmp_path / "here")  # PNG bytes included


def failing_in_children(monkeypatch) -> list[int]:
    """Make plot_boundary crash in any child; the pids it drew in (here) go in the list."""
    from rotorstab.output import plots

    parent = os.getpid()
    real = plots.plot_boundary
    drawn_by: list[int] = []

    def fails_in_the_child(result, path):
        if os.getpid() != parent:
            os._exit(3)  # as a crash of the child would: no file, a bad exit status
        drawn_by.append(os.getpid())
        return real(result, path)

    monkeypatch.setattr(plots, "plot_boundary", fails_in_the_child)
    return drawn_by


def test_a_child_that_fails_is_not_trusted_the_figure_is_drawn_here(tmp_path, monkeypatch):
    drawn_by = failing_in_children(monkeypatch)
    files = write_outputs(synthetic_result(PLANE_CASE, tmp_path), command=COMMAND, beside=True)
    assert drawn_by == [os.getpid()]
    assert (tmp_path / "boundary.png") in files and (tmp_path / "boundary.png").stat().st_size


def test_an_error_drawing_is_raised_here_as_without_the_child(tmp_path, monkeypatch):
    from rotorstab.output import plots

    def broken(result, path):
        raise RuntimeError("renderer crashed")

    monkeypatch.setattr(plots, "plot_boundary", broken)
    with pytest.raises(RuntimeError, match="renderer crashed"):
        write_outputs(synthetic_result(PLANE_CASE, tmp_path), command=COMMAND, beside=True)
    assert not (tmp_path / "run.json").exists()
