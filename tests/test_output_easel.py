"""The figures drawn by an easel forked ahead (rotorstab.output.easel): the same files as
drawn here, drawn by the child, and nothing trusted that the child did not finish."""

from __future__ import annotations

import os

import pytest
from test_output_beside import failing_in_children
from test_output_files import PLANE_CASE, synthetic_result
from typer.testing import CliRunner

from rotorstab.cli import app
from rotorstab.output import easel as easel_module
from rotorstab.output import write_outputs
from rotorstab.output.easel import Easel
from rotorstab.sweep import forkpool

pytestmark = pytest.mark.skipif(not forkpool.FORK_AVAILABLE, reason="needs a fork start")

COMMAND = ["rotorstab", "sweep", "case.yaml"]


def _files(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.name != "run.json"}


def _drawn_by(monkeypatch, log):
    """Make plot_boundary note the pid of the process that draws (before any fork)."""
    from rotorstab.output import plots

    real = plots.plot_boundary

    def noting(result, path):
        with open(log, "a") as fh:
            fh.write(f"{os.getpid()}\n")
        return real(result, path)

    monkeypatch.setattr(plots, "plot_boundary", noting)


def _gone(pid):
    with pytest.raises(ChildProcessError):  # reaped: neither running nor a zombie
        os.waitpid(pid, os.WNOHANG)


def test_the_easel_draws_the_files_drawn_here_in_its_child(tmp_path, monkeypatch):
    here = write_outputs(synthetic_result(PLANE_CASE, tmp_path / "here"), command=COMMAND)
    log = tmp_path / "drawn_by"
    _drawn_by(monkeypatch, log)
    easel = Easel(["plots"])
    child = easel._pid
    assert easel.ready(timeout=60)
    files = write_outputs(
        synthetic_result(PLANE_CASE, tmp_path / "easel"), command=COMMAND, easel=easel
    )
    assert [p.name for p in files] == [p.name for p in here]
    assert _files(tmp_path / "easel") == _files(tmp_path / "here")  # PNG bytes included
    assert log.read_text().split() == [str(child)]  # drawn once, by the easel's child
    _gone(child)


def test_a_child_that_fails_is_not_trusted_the_figure_is_drawn_here(tmp_path, monkeypatch):
    drawn_by = failing_in_children(monkeypatch)
    easel = Easel(["plots"])
    assert easel.ready(timeout=60)
    files = write_outputs(synthetic_result(PLANE_CASE, tmp_path), command=COMMAND, easel=easel)
    assert drawn_by == [os.getpid()]
    assert (tmp_path / "boundary.png") in files and (tmp_path / "boundary.png").stat().st_size


def test_an_error_drawing_is_raised_here_as_without_the_easel(tmp_path, monkeypatch):
    from rotorstab.output import plots

    def broken(result, path):
        raise RuntimeError("renderer crashed")

    monkeypatch.setattr(plots, "plot_boundary", broken)
    with pytest.raises(RuntimeError, match="renderer crashed"):
        easel = Easel([])
        assert easel.ready(timeout=60)
        write_outputs(synthetic_result(PLANE_CASE, tmp_path), command=COMMAND, easel=easel)
    assert not (tmp_path / "run.json").exists()


def test_a_result_too_large_to_send_is_drawn_beside_the_tables(tmp_path, monkeypatch):
    write_outputs(synthetic_result(PLANE_CASE, tmp_path / "here"), command=COMMAND)
    monkeypatch.setattr(easel_module, "MAX_PAYLOAD_POINTS", -1)
    log = tmp_path / "drawn_by"
    _drawn_by(monkeypatch, log)
    easel = Easel(["plots"])
    child = easel._pid
    assert easel.ready(timeout=60)
    write_outputs(
        synthetic_result(PLANE_CASE, tmp_path / "beside"), command=COMMAND, easel=easel,
        beside=True,
    )  # fmt: skip
    assert _files(tmp_path / "beside") == _files(tmp_path / "here")
    drawers = log.read_text().split()
    assert len(drawers) == 1 and drawers[0] not in (str(child), str(os.getpid()))
    _gone(child)


def _no_privilege(monkeypatch):
    """As for a user: a niceness cannot be lowered (setpriority fails with EPERM)."""

    def refused(*args):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(easel_module.os, "setpriority", refused)


def test_an_easel_not_ready_is_not_waited_for_the_figure_is_drawn_beside(tmp_path, monkeypatch):
    log = tmp_path / "drawn_by"
    _drawn_by(monkeypatch, log)
    easel = Easel(["no_such_module"])  # its import fails: it never says it is ready
    child = easel._pid
    assert not easel.ready(timeout=0.5)
    _no_privilege(monkeypatch)  # and it cannot be put back at the sweep's priority
    write_outputs(
        synthetic_result(PLANE_CASE, tmp_path / "out"), command=COMMAND, easel=easel,
        beside=True,
    )  # fmt: skip
    drawers = log.read_text().split()
    assert len(drawers) == 1 and drawers[0] not in (str(child), str(os.getpid()))
    _gone(child)


def test_an_easel_still_importing_is_waited_for_where_its_priority_can_be_restored(
    tmp_path, monkeypatch
):
    if os.geteuid() != 0:
        pytest.skip("lowering a niceness needs root (or CAP_SYS_NICE)")
    log = tmp_path / "drawn_by"
    _drawn_by(monkeypatch, log)
    easel = Easel(["plots"])
    child = easel._pid
    write_outputs(synthetic_result(PLANE_CASE, tmp_path / "out"), command=COMMAND, easel=easel)
    assert log.read_text().split() == [str(child)]  # it finished its imports, then drew
    _gone(child)


def test_an_easel_closed_unused_leaves_no_process():
    easel = Easel(["plots"])
    child = easel._pid
    assert child is not None
    easel.close()
    easel.close()  # idempotent
    _gone(child)
    assert easel.draw(object(), []) is None  # a closed easel draws nothing


def test_a_two_worker_sweep_draws_on_an_easel_the_files_of_one_worker(tmp_path, monkeypatch):
    import rotorstab.output

    case = tmp_path / "case.yaml"
    case.write_text(
        "name: easel\nparameters:\n  p: {start: 1.0, stop: 1.3, num: 4}\n"
        "  omega_zeta: {start: 0.9, stop: 1.7, num: 5}\n  mu: 0.3\n"
        "solver:\n  method: cheb\n  tol: 1.0e-8\n"
    )
    log = tmp_path / "drawn_by"
    _drawn_by(monkeypatch, log)
    opened = []

    class Noted(Easel):
        def __init__(self, modules):
            super().__init__(modules)
            opened.append((modules, self._pid))

        def draw(self, result, figures):
            assert self.ready(timeout=60)  # (a 20-point sweep may finish before)
            return super().draw(result, figures)

    monkeypatch.setattr(rotorstab.output, "Easel", Noted)
    runner = CliRunner()
    for workers in ("1", "2"):
        out = tmp_path / f"w{workers}"
        result = runner.invoke(app, ["sweep", str(case), "-o", str(out), "-j", workers, "-q"])
        assert result.exit_code == 0, result.output
    # -j 1 draws here; -j 2 opened one easel once the grid was done, and it drew.
    assert opened == [(["plots"], opened[0][1])]
    assert log.read_text().split() == [str(os.getpid()), str(opened[0][1])]
    _gone(opened[0][1])
    kept = ("points.csv", "exponents.csv", "boundary.csv", "boundary.png")
    one, two = _files(tmp_path / "w1"), _files(tmp_path / "w2")
    assert all(name in one for name in kept)
    assert {k: one[k] for k in kept} == {k: two[k] for k in kept}
