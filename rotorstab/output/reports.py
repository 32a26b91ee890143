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

Without an ``expect:`` section neither file is written (the output set stays as before),
and those of an earlier run into the same folder are removed.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rotorstab.output.atomic import atomic_write_text
from rotorstab.output.csvfiles import write_csv
from rotorstab.sweep.expect import Check, check_result

__all__ = [
    "DIFF_COLUMNS", "JUNIT_NAME", "SUMMARY_NAME", "format_diff", "junit_xml", "summary_markdown",
    "write_diff_csv", "write_reports",
]  # fmt: skip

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
        ``[junit.xml, summary.md]``, or ``[]`` when the case has no ``expect:`` (then
        the two files of an earlier run are removed).
    """
    if getattr(result.case, "expect", None) is None:
        # Reports of an earlier run with expectations would now describe a case that
        # no longer has them: a CI system must not read them as this run's.
        for name in (JUNIT_NAME, SUMMARY_NAME):
            (out / name).unlink(missing_ok=True)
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
        ET.SubElement(props, "property", name=name, value=_xml(str(value)))
    for check in checks:
        file, line = _file_line(check.where)
        attrs = {"classname": f"rotorstab.{case.name}", "name": _xml(check.name), "time": "0"}
        attrs |= {"file": _xml(file)} | ({"line": line} if line else {})
        test = ET.SubElement(suite, "testcase", **attrs)
        if not check.passed:
            message = _xml(check.message())
            failure = ET.SubElement(test, "failure", message=message, type="expectation")
            failure.text = message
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


def _xml(text: str) -> str:
    """Text that XML 1.0 and UTF-8 can hold (control characters, lone surrogates: ``?``)."""
    return re.sub(r"[\x00-\x08\x0b\x0c\x0e-\x1f\ud800-\udfff\ufffe\uffff]", "?", text)


def _cell(text: str) -> str:
    """Text safe inside one Markdown table cell (no pipes, no line breaks)."""
    return _xml(" ".join(str(text).split())).replace("|", "\\|")


def _file_line(where: str) -> tuple[str, str | None]:
    """``("case.yaml", "12")`` from ``case.yaml:12: expect.stable``."""
    head = where.rsplit(": ", 1)[0]
    file, _, line = head.rpartition(":")
    if file and line.isdigit():
        return file, line
    return head, None


# ----------------------------------------------------------------------------- diff
#: diff.csv columns besides the parameter keys (which come second, after ``kind``).
DIFF_COLUMNS = [
    "old_status", "new_status", "old_max_real_exponent", "new_max_real_exponent",
    "delta", "distance",
]  # fmt: skip


def write_diff_csv(diff: Any, path: Path) -> Path:
    """diff.csv: one row per difference of a :class:`~rotorstab.sweep.diff.DiffResult`.

    Columns ``kind``, the parameter keys (empty where a boundary point has none),
    :data:`DIFF_COLUMNS`. A header only when the folders are equal within T.
    """
    columns = ["kind", *diff.keys, *DIFF_COLUMNS]
    rows = []
    for d in diff.differences:
        row = dict.fromkeys(columns)
        row.update({k: v for k, v in d.values.items() if k in row})
        row.update(
            kind=d.kind, old_status=d.old_status, new_status=d.new_status,
            old_max_real_exponent=d.old_nu, new_max_real_exponent=d.new_nu,
            delta=d.delta, distance=d.distance,
        )  # fmt: skip
        rows.append(row)
    return write_csv(path, rows, columns)


def format_diff(diff: Any) -> str:
    """The summary table of ``rotorstab diff`` and its verdict line.

    Parameters
    ----------
    diff : rotorstab.sweep.diff.DiffResult

    Returns
    -------
    str
        Lines ending in a newline.
    """
    t = diff.tol
    rows = [
        ("points compared (common)", str(diff.common)),
        ("only in OLD", str(diff.only_old)),
        ("only in NEW", str(diff.only_new)),
        ("status changes", str(diff.status_changes)),
        (f"|Δ max_real_exponent| > {t:g}", str(diff.exponent_changes)),
        ("largest |Δ max_real_exponent|", f"{diff.largest_delta:.3g}"),
        ("boundary points (OLD, NEW)", "{}, {}".format(*diff.boundary_points)),
        (f"boundary points moved > {t:g}", str(diff.boundary_moved)),
        ("largest boundary move", f"{diff.largest_move:.3g}"),
    ]
    width = max(len(name) for name, _ in rows)
    lines = [f"rotorstab diff: OLD {diff.old}  NEW {diff.new}  tol {t:g}"]
    lines += [f"  {name:<{width}}  {value:>10}" for name, value in rows]
    lines += [f"  note: {note}" for note in diff.notes]
    lines += [f"  grids differ: {note}" for note in diff.grid_notes]
    if not diff.comparable:
        verdict = "not comparable (the grids differ; the common points are compared above)"
        if diff.common == 0:
            verdict = "not comparable (no point in common)"
    elif diff.equal:
        verdict = f"equal within {t:g}"
    else:
        verdict = f"different: {len(diff.differences)} differences beyond {t:g}"
    lines.append(f"rotorstab diff: {verdict}")
    return "\n".join(lines) + "\n"
