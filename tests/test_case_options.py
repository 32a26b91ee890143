"""A case's solver options and a --method that overrides the case's method.

An option the overriding method does not have used to be dropped silently; it is now
refused (exit 2, naming the file, line and key), and options it does have are kept.
"""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from rotorstab.cli import app
from rotorstab.sweep.case import CaseError, parse_case

TEXT = """\
name: options
parameters:
  blades: 1
solver:
  method: cheb
  options:
    terms: 40
"""


def test_an_option_the_new_method_lacks_is_refused_with_its_line():
    case = parse_case(TEXT, "case.yaml")
    with pytest.raises(CaseError) as info:
        case.with_overrides(method="rk45")
    assert info.value.line == 7 and info.value.key == "solver.options.terms"
    assert str(info.value).startswith("case.yaml:7: solver.options.terms: ")
    assert "rk45" in str(info.value) and "atol, passes, rtol" in str(info.value)


def test_options_the_new_method_has_are_kept():
    case = parse_case(TEXT, "case.yaml").with_overrides(method="cheb-ss")
    assert case.method == "cheb-ss" and case.options == {"terms": 40}


def test_the_cli_refuses_it_with_exit_2_and_one_line(tmp_path):
    path = tmp_path / "case.yaml"
    path.write_text(TEXT)
    result = CliRunner().invoke(
        app, ["sweep", str(path), "--method", "rk45", "--out", str(tmp_path / "out")]
    )
    assert result.exit_code == 2
    assert f"{path}:7: solver.options.terms" in result.output
    assert "Traceback" not in result.output
    assert not (tmp_path / "out").exists()
