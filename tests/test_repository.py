"""The repository stands alone: no pointer outside it, a license, cases named for papers."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
# Built from pieces, so that this file does not match itself.
FORBIDDEN = [
    re.compile(r"\.\./" + "shared"),
    re.compile("seed" + r"[ -]?0\d\d", re.IGNORECASE),
    re.compile("MODEL" + r"\.md"),
    re.compile(r"\bO" + r"CR\b"),
]


def _tracked_text_files():
    try:
        out = subprocess.run(
            ["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True
        ).stdout.split()
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    for name in out:
        path = ROOT / name
        if path.suffix in {".png"} or not path.is_file():
            continue
        yield name, path.read_text(encoding="utf-8", errors="replace")


def test_no_file_points_outside_the_repository_or_to_internal_notes():
    found = [
        f"{name}:{text[: m.start()].count(chr(10)) + 1}: {m.group(0)}"
        for name, text in _tracked_text_files()
        for pattern in FORBIDDEN
        for m in pattern.finditer(text)
    ]
    assert found == []


def test_license_is_bsd_3_clause():
    text = (ROOT / "LICENSE").read_text()
    assert "BSD 3-Clause License" in text
    assert "Copyright (c) 2026, the rotorstab developers" in text


def test_the_model_is_documented_with_references():
    text = (ROOT / "docs" / "model.md").read_text()
    for needed in ("Kaza", "Kvaternik", "Journal of Aircraft", "1979", "Wu", "Sinha", "1994"):
        assert needed in text
    assert "docs/model.md" in (ROOT / "README.md").read_text()


@pytest.mark.parametrize("path", sorted((ROOT / "configs").glob("*.yaml")), ids=lambda p: p.name)
def test_bundled_cases_are_named_as_their_files(path):
    case = yaml.safe_load(path.read_text())
    assert case["name"] == path.stem
    assert case.get("output", {}).get("dir", f"results/{path.stem}") == f"results/{path.stem}"


def test_every_example_picture_has_its_case():
    for png in (ROOT / "examples").glob("*.png"):
        stem = png.stem.removesuffix("-fan").removesuffix("-path")  # fan plot, blade path
        assert (ROOT / "configs" / f"{stem}.yaml").exists(), png.name
