"""The dask backend: the same sweep on a dask.distributed cluster gives the same rows."""

from __future__ import annotations

import builtins
import json

import pytest
from typer.testing import CliRunner

from rotorstab.cli import app
from rotorstab.errors import ConfigError
from rotorstab.sweep.case import parse_case
from rotorstab.sweep.runner import run_sweep
from rotorstab.sweep.workers import check_backend

# 4 x 5 = 20 points across the unstable band omega_zeta ~ p: boundaries are refined too.
CASE = """
name: dask-small
parameters:
  p: {start: 1.0, stop: 1.3, num: 4}
  omega_zeta: {start: 0.9, stop: 1.7, num: 5}
  mu: 0.3
solver:
  method: cheb
  tol: 1.0e-8
"""


def _curves(result):
    return [(c.fixed, c.p.tolist(), c.omega_zeta.tolist()) for c in result.boundaries]


def test_a_local_dask_cluster_gives_exactly_the_in_process_rows(tmp_path):
    pytest.importorskip("distributed")
    case = parse_case(CASE, "dask-small.yaml")
    local = run_sweep(case, tmp_path / "local", workers=1)
    dask = run_sweep(case, tmp_path / "dask", workers=2, backend="dask")
    assert dask.backend == "dask" and len(dask.points) == 20
    assert list(dask.points) == list(local.points)  # every value, bit for bit
    assert list(dask.exponents) == list(local.exponents)
    assert dask.counts == local.counts and dask.counts["unstable"] > 0
    assert _curves(dask) == _curves(local) and dask.boundaries

    # The journal is the same kind of journal: a loky run resumes from it, computing nothing.
    again = run_sweep(case, tmp_path / "dask", workers=2)
    assert again.resumed == 20 and list(again.points) == list(local.points)


def test_backend_names_are_checked():
    assert check_backend("loky") == "loky" and check_backend("dask", "tcp://h:8786") == "dask"
    with pytest.raises(ConfigError, match="unknown backend 'ray'"):
        check_backend("ray")
    with pytest.raises(ConfigError, match="--backend dask"):
        check_backend("loky", "tcp://h:8786")


def test_without_dask_installed_the_cli_says_so_in_one_line(tmp_path, monkeypatch):
    real_import = builtins.__import__

    def no_distributed(name, *args, **kwargs):
        if name == "distributed" or name.startswith("distributed."):
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_distributed)
    path = tmp_path / "c.yaml"
    path.write_text(CASE)
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["sweep", str(path), "-o", str(out), "--backend", "dask"])
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.output
    assert lines[0].startswith("rotorstab: error: the dask backend needs dask.distributed")
    assert "pip install 'rotorstab[dask]'" in lines[0]
    assert not out.exists()  # refused before any work


@pytest.mark.parametrize(
    ("args", "message"),
    [(["--backend", "ray"], "unknown backend 'ray'"),
     (["--scheduler", "tcp://127.0.0.1:1"], "needs the dask backend")],
)  # fmt: skip
def test_bad_backend_options_exit_2(tmp_path, args, message):
    path = tmp_path / "c.yaml"
    path.write_text(CASE)
    result = CliRunner().invoke(app, ["sweep", str(path), "-o", str(tmp_path / "o"), *args])
    assert result.exit_code == 2 and message in result.stderr


@pytest.mark.slow
def test_cli_dask_run_records_the_backend(tmp_path):
    pytest.importorskip("distributed")
    path = tmp_path / "c.yaml"
    path.write_text(CASE.replace("num: 5", "num: 2").replace("num: 4", "num: 2"))
    out = tmp_path / "o"
    result = CliRunner().invoke(
        app, ["sweep", str(path), "-o", str(out), "-q", "-j", "2", "--backend", "dask"]
    )
    assert result.exit_code == 0, result.output
    record = json.loads((out / "run.json").read_text())
    assert record["backend"] == "dask" and record["n_points"] == 4
    assert record["command"][-2:] == ["--backend", "dask"]
