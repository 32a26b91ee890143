"""docs/ci.md runs as written: its case file, baseline commands and pipeline steps are
read out of the document and executed on its tiny grid, so the document cannot drift.

The GitHub Actions steps are interpreted as the runner would: ``run:`` steps in bash
with ``-eo pipefail``, a failed step skips the later ones unless ``if: always()``, and
the cache is a hit (the project's ``.venv`` is this test's interpreter), so the install
step is skipped; the install commands are checked against the README instead. Of the
``uses:`` steps, the test report's and the upload's paths must exist. Each pipeline run
starts worker processes (``--workers 2``, as documented): the failing pipelines are
marked slow.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
DOC = REPO / "docs" / "ci.md"
FENCED = re.compile(r"^```(\w+)\n(.*?)^```", re.S | re.M)
#: Actions that need nothing here: the checkout is the project folder, the interpreter
#: is this one, the cache is a hit.
PASSIVE = ("actions/checkout", "actions/setup-python", "actions/cache")


def blocks(lang: str) -> list[str]:
    return [body for kind, body in FENCED.findall(DOC.read_text()) if kind == lang]


def block_starting(lang: str, first_line: str) -> str:
    (body,) = [b for b in blocks(lang) if b.startswith(first_line)]
    return body


def workflow_steps() -> list[dict]:
    flow = yaml.safe_load(block_starting("yaml", "# .github/workflows/"))
    (job,) = flow["jobs"].values()
    return job["steps"]


def shell(script: str, cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run(
        ["bash", "--noprofile", "--norc", "-eo", "pipefail", "-c", script],
        cwd=cwd, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip


@pytest.fixture(scope="module")
def project(tmp_path_factory) -> Path:
    """A project folder: the doc's case file, a .venv that is this interpreter, a baseline."""
    root = tmp_path_factory.mktemp("project")
    case = block_starting("yaml", "# ci/smoke.yaml")
    (root / "ci").mkdir()
    (root / "ci" / "smoke.yaml").write_text(case)
    bin_ = root / ".venv" / "bin"
    bin_.mkdir(parents=True)
    for name, command in (("python", ""), ("rotorstab", " -m rotorstab")):
        (bin_ / name).write_text(f'#!/bin/sh\nexec "{sys.executable}"{command} "$@"\n')
        (bin_ / name).chmod(0o755)
    (script,) = [b for b in blocks("sh") if "--out ci/baseline" in b]
    # git belongs to the reader's repository, not to this folder.
    commands = "\n".join(ln for ln in script.splitlines() if not ln.startswith("git "))
    done = shell(commands, root, dict(os.environ))
    assert done.returncode == 0, done.stderr
    assert (root / "ci" / "baseline" / "points.csv").is_file()
    assert "ci/baseline/points.csv" in script and "ci/baseline/boundary.csv" in script
    return root


def run_pipeline(folder: Path) -> dict[str, object]:
    """Every step's outcome by name: a return code, ``"skipped"`` or ``"used"``."""
    summary = folder / "step-summary.md"
    env = dict(os.environ, GITHUB_STEP_SUMMARY=str(summary))
    outcome: dict[str, object] = {}
    failed = False
    for number, step in enumerate(workflow_steps()):
        name = step.get("name", step.get("uses", str(number)))
        condition = step.get("if")
        if condition == "always()":
            run = True
        elif condition == "steps.cache.outputs.cache-hit != 'true'":
            run = False  # the cache hit: .venv is there
        elif condition is None:
            run = not failed
        else:
            pytest.fail(f"docs/ci.md: step {name!r} has a condition the test does not know")
        if not run:
            outcome[name] = "skipped"
            continue
        if "run" in step:
            done = shell(step["run"], folder, env)
            outcome[name] = done.returncode
            outcome[f"{name}:stderr"] = done.stderr
            failed |= done.returncode != 0
            continue
        action = step["uses"].split("@")[0]
        if action == "mikepenz/action-junit-report":
            outcome["junit"] = ET.parse(folder / step["with"]["report_paths"]).getroot()
        elif action == "actions/upload-artifact":
            assert (folder / step["with"]["path"]).is_dir()
        else:
            assert action in PASSIVE, f"docs/ci.md uses {action}, unknown to this test"
        outcome[name] = "used"
    outcome["summary"] = summary.read_text() if summary.exists() else ""
    return outcome


def fresh(project: Path, tmp_path: Path) -> Path:
    folder = tmp_path / "checkout"
    shutil.copytree(project, folder, symlinks=True)
    return folder


def test_the_install_step_uses_the_readmes_commands():
    (install,) = [s for s in workflow_steps() if s.get("name") == "Install"]
    readme = (REPO / "README.md").read_text()
    lines = [ln.strip() for ln in install["run"].splitlines() if ln.strip()]
    assert lines and all(ln in readme for ln in lines)
    # The cache key follows the dependencies and the interpreter.
    (cache,) = [s for s in workflow_steps() if s.get("uses", "").startswith("actions/cache")]
    assert (
        "hashFiles('pyproject.toml')" in cache["with"]["key"] and cache["with"]["path"] == ".venv"
    )


def test_the_documented_pipeline_passes(project, tmp_path):
    outcome = run_pipeline(fresh(project, tmp_path))
    assert outcome["Install"] == "skipped"
    assert outcome["Smoke sweep with expectations"] == 0, outcome
    assert outcome["Compare with the baseline"] == 0, outcome
    suite = outcome["junit"].find("testsuite")
    assert suite.get("tests") == "5" and suite.get("failures") == "0"
    assert "**PASS**: all 5 expectations met" in outcome["summary"]


@pytest.mark.slow
def test_a_failed_expectation_stops_the_pipeline_at_the_sweep(project, tmp_path):
    folder = fresh(project, tmp_path)
    case = folder / "ci" / "smoke.yaml"
    flipped = case.read_text().replace(
        "omega_zeta: 1.2, stable: false", "omega_zeta: 1.2, stable: true"
    )
    assert flipped != case.read_text()
    case.write_text(flipped)
    outcome = run_pipeline(folder)
    assert outcome["Smoke sweep with expectations"] == 1
    lines = outcome["Smoke sweep with expectations:stderr"].strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rotorstab: expectation failed: ci/smoke.yaml:")
    assert f"    {lines[0]}\n" in DOC.read_text()  # the document shows this very line
    assert outcome["Summary"] == 0 and "**FAIL**: 1 of 5" in outcome["summary"]
    assert outcome["junit"].find("testsuite").get("failures") == "1"
    assert outcome["Compare with the baseline"] == "skipped"


@pytest.mark.slow
def test_changed_results_stop_the_pipeline_at_the_diff(project, tmp_path):
    folder = fresh(project, tmp_path)
    points = folder / "ci" / "baseline" / "points.csv"
    header, *rows = points.read_text().splitlines()
    column = header.split(",").index("max_real_exponent")
    fields = rows[0].split(",")
    fields[column] = repr(float(fields[column]) + 1e-4)  # as if the code had changed
    points.write_text("\n".join([header, ",".join(fields), *rows[1:]]) + "\n")
    outcome = run_pipeline(folder)
    assert outcome["Smoke sweep with expectations"] == 0
    assert outcome["Compare with the baseline"] == 1
    diff = (folder / "results" / "ci-smoke" / "diff.csv").read_text().splitlines()
    assert len(diff) == 2 and diff[1].startswith("exponent,")
