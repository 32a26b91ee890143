"""junit.xml and summary.md from hand-made results: structure, escaping, counts."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from rotorstab.output.reports import junit_xml, summary_markdown, write_reports
from rotorstab.sweep.case import parse_case
from rotorstab.sweep.expect import check_result

CASE = """\
name: r
parameters:
  p: [1.0, 1.2]
  omega_zeta: [0.9, 1.2]
expect:
  stable: all
  points:
    - {p: 1.0, omega_zeta: 0.9, name: "a <b> & c|d", stable: true}
"""


def result(source: str, status: list[str], nu: list[float]):
    case = parse_case(CASE, source)
    grid = [(p, w) for p in (1.0, 1.2) for w in (0.9, 1.2)]
    columns = {
        "index": np.arange(4),
        "p": np.array([g[0] for g in grid], dtype=object),
        "omega_zeta": np.array([g[1] for g in grid], dtype=object),
        "status": np.array(status, dtype=object),
        "max_real_exponent": np.array(nu, dtype=float),
    }
    counts = {s: status.count(s) for s in ("ok", "unstable", "suspect", "failed")}
    return SimpleNamespace(
        case=case, points=[{}] * 4, counts=counts, timings={"total_s": 1.5},
        columns=lambda keys: {k: columns[k] for k in ("index", *keys, "status",
                                                       "max_real_exponent")},
    )  # fmt: skip


def test_junit_has_one_case_per_expectation_and_survives_odd_names(tmp_path):
    r = result("odd\x01<name>&.yaml", ["ok", "unstable", "ok", "ok"], [-0.1, 0.2, -0.1, -0.1])
    checks = check_result(r)
    root = ET.fromstring(junit_xml(r, checks).encode())
    suite = root.find("testsuite")
    assert suite.get("tests") == "2" and suite.get("failures") == "1"
    first, second = suite.findall("testcase")
    assert first.get("name") == "stable: all" and first.get("line") == "6"
    assert first.get("file") == "odd?<name>&.yaml"
    assert "1 of 4 points fail: point 1 (p=1, omega_zeta=1.2)" in first.find("failure").text
    assert second.get("name") == "a <b> & c|d: stable true" and second.find("failure") is None
    props = {p.get("name"): p.get("value") for p in suite.find("properties")}
    assert props["points"] == "4" and props["points_unstable"] == "1"


def test_summary_counts_rows_and_escaped_cells(tmp_path):
    r = result("c.yaml", ["ok"] * 4, [-0.1] * 4)
    text = summary_markdown(r, check_result(r), [Path("out/boundary.png")])
    assert "**PASS**: all 2 expectations met" in text
    assert "| 4 | 4 | 0 | 0 | 0 |" in text
    assert "`a <b> & c\\|d: stable true`" in text  # a pipe would split the cell
    assert "Picture: `out/boundary.png`" in text
    # Every table row has the header's number of cells.
    table = [ln for ln in text.splitlines() if ln.startswith("| `")]
    assert len(table) == 2
    assert all(ln.replace("\\|", "").count("|") == 5 for ln in table)


def test_no_expect_section_no_reports(tmp_path):
    r = result("c.yaml", ["ok"] * 4, [-0.1] * 4)
    r.case = parse_case(CASE.split("expect:")[0], "c.yaml")
    (tmp_path / "junit.xml").write_text("stale")  # from a run that had expectations
    (tmp_path / "summary.md").write_text("stale")
    assert write_reports(r, tmp_path) == [] and list(tmp_path.iterdir()) == []
