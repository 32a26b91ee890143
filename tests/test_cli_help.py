"""Help texts read as a new user expects: usage lines, value labels, papers cited."""

from __future__ import annotations

import re

import pytest
from typer.testing import CliRunner

from rotorstab.cli import app

runner = CliRunner()


def _help(command: str) -> str:
    return runner.invoke(app, [command, "--help"], prog_name="rotorstab", terminal_width=100).output


@pytest.mark.parametrize(("command", "usage"), [
    ("sweep", "rotorstab sweep [OPTIONS] CASE.yaml"),
    ("compare", "rotorstab compare [OPTIONS] [CASE.yaml]"),
])  # fmt: skip
def test_usage_lines_have_no_braces(command, usage):
    line = next(x for x in _help(command).splitlines() if "Usage:" in x)
    assert usage in " ".join(line.split()) and "{" not in line


@pytest.mark.parametrize("command", ["sweep", "compare"])
def test_out_is_labelled_a_path_in_every_command(command):
    text = _help(command)
    assert re.search(r"--out\s+-o\s+<path>", text), text


def test_help_cites_papers_not_internal_numbers():
    text = " ".join(_help("compare").split())
    assert "Wu & Sinha" in text and "seed" not in text.lower()
    assert "dop853" in text  # the default method set includes it
