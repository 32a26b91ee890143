"""Reports for CI systems: ``junit.xml`` and ``summary.md`` of a sweep with expectations.

A case with an ``expect:`` section (:mod:`rotorstab.sweep.expect`) gets two more files
in its output folder, written with the others (before run.json, atomically):

- ``junit.xml`` — one ``<testcase>`` per expectation (the grid-wide ``stable``, the
  grid-wide bounds, each named point), a ``<failure>`` with the one-line reason when it
  fails; the suite carries the point counts as properties. Every CI system that shows
  test results reads this format (JUnit XML as written by pytest's ``--junitxml``).
- ``summary.md`` — a short Markdown page: pass/fail, the counts per status, one table
  row per expectation, the picture's path and the solver. GitHub Actions shows it when
  it is appended to ``$GITHUB_STEP_SUMMARY``; GitLab and others can attach it.

Without an ``expect:`` section neither file is written (the output set stays as before).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rotorstab.output.atomic import atomic_write_text
from rotorstab.sweep.expect import Check, check_result

__all__ = ["JUNIT_NAME", "SUMMARY_NAME", "junit_xml", "summary_markdown", "write_reports"]

JUNIT_NAME = "junit.xml"
SUMMARY_NAME = "summary.md"
_STATUSES = ("ok", "unstable", "suspect", "failed")


def write_reports(result: Any, out: Path, written: Sequence[Path] = ()) -> list[Path]:
    """Write junit.xml and summary.md for a sweep whose case has expectations.

    Parameters
    ----------
    result : rotorstab.sweep.runner.SweepResult
        The finished sweep.
    out : Path
        The output folder.
    written : sequence of Path
        The files already written (the picture among them is named in summary.md).

    Returns
    -------
    list of Path
        ``[junit.xml, summary.md]``, or ``[]`` when the case has no ``expect:``.
    """
    if getattr(result.case, "expect", None) is None:
        return []
    checks = check_result(result)
    pictures = [Path(f) for f in written if Path(f).suffix == ".png"]
    junit = out / JUNIT_NAME
    summary = out / SUMMARY_NAME
    atomic_write_text(junit, junit_xml(result, checks))
    atomic_write_text(summary, summary_markdown(result, checks, pictures))
    return [junit, summary]


def junit_xml(result: Any, checks: Sequence[Check]) -> str:
    """The JUnit XML text: one test suite (the case), one test case per check.

    Parameters
    ----------
    result : SweepResult
    checks : sequence of Check

    Returns
    -------
    str
        An XML document (UTF-8 declaration, a ``<testsuites>`` root).
    """
    case = result.case
    failures = sum(not c.passed for c in checks)
    seconds = f"{float(result.timings.get('total_s', 0.0) or 0.0):.3f}"
    counts = {k: str(v) for k, v in {"tests": len(checks), "failures": failures}.items()}
    root = ET.Element("testsuites", name="rotorstab", errors="0", time=seconds, **counts)
    suite = ET.SubElement(
        root, "testsuite", name=f"rotorstab.{case.name}", errors="0", skipped="0",
        time=seconds, **counts,
    )  # fmt: skip
    props = ET.SubElement(suite, "properties")
    for name, value in (
        ("case", case.source),
        ("points", len(result.points)),
        *((f"points_{s}", result.counts.get(s, 0)) for s in _STATUSES),
        ("method", case.method),
        ("tol", repr(case.tol)),
    ):
        ET.SubElement(props, "property", name=name, value=str(value))
    for check in checks:
        file, line = _file_line(check.where)
        attrs = {"classname": f"rotorstab.{case.name}", "name": check.name, "time": "0"}
        attrs |= {"file": file} | ({"line": line} if line else {})
        test = ET.SubElement(suite, "testcase", **attrs)
        if not check.passed:
            failure = ET.SubElement(test, "failure", message=check.message(), type="expectation")
            failure.text = check.message()
        else:
            ET.SubElement(test, "system-out").text = f"{check.points} points checked"
    ET.indent(root)
    body = ET.tostring(root, encoding="unicode")
    return f'<?xml version="1.0" encoding="UTF-8"?>\n{body}\n'


def summary_markdown(result: Any, checks: Sequence[Check], pictures: Sequence[Path] = ()) -> str:
    """The Markdown summary: verdict, counts, one row per expectation, picture, solver.

    Parameters
    ----------
    result : SweepResult
    checks : sequence of Check
    pictures : sequence of Path
        Picture files written for the sweep (their paths are shown).

    Returns
    -------
    str
    """
    case = result.case
    failed = [c for c in checks if not c.passed]
    verdict = (
        f"**FAIL**: {len(failed)} of {len(checks)} expectations failed"
        if failed
        else f"**PASS**: all {len(checks)} expectations met"
    )
    lines = [f"# rotorstab: {_cell(case.name)}", "", verdict, ""]
    lines += [
        "| points | " + " | ".join(_STATUSES) + " |",
        "|---:|" + "---:|" * len(_STATUSES),
        f"| {len(result.points)} | "
        + " | ".join(str(result.counts.get(s, 0)) for s in _STATUSES)
        + " |",
        "",
        "| expectation | where | points | result |",
        "|---|---|---:|---|",
    ]
    for c in checks:
        outcome = "pass" if c.passed else f"**FAIL**: {c.reason}"
        lines.append(f"| `{_cell(c.name)}` | {_cell(c.where)} | {c.points} | {_cell(outcome)} |")
    lines.append("")
    lines += [f"Picture: `{_cell(str(picture))}`  " for picture in pictures]
    lines += [f"Solver: `{case.method}`, tol {case.tol:g}; case `{_cell(case.source)}`", ""]
    return "\n".join(lines)


def _cell(text: str) -> str:
    """Text safe inside one Markdown table cell (no pipes, no line breaks)."""
    return " ".join(str(text).split()).replace("|", "\\|")


def _file_line(where: str) -> tuple[str, str | None]:
    """``("case.yaml", "12")`` from ``case.yaml:12: expect.stable``."""
    head = where.rsplit(": ", 1)[0]
    file, _, line = head.rpartition(":")
    if file and line.isdigit():
        return file, line
    return head, None
