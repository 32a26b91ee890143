"""The layering rule of docs/architecture.md, checked by reading every import.

A module may import from its own layer and the layers below it only; matplotlib only
in output/; cli/ holds no numerics (no numpy/scipy import).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "rotorstab"

# Lower number = lower layer. The package's own __init__/__main__ are the façade.
# blade/ (rotating-blade structural dynamics) sits beside model/: neither imports the other.
# launch.py, the entry point, only imports cli/ (and errors.py).
LAYERS = {
    "errors": 0, "floquet": 1, "model": 2, "blade": 2, "sweep": 3, "output": 4, "cli": 5,
    "launch": 6,
}  # fmt: skip
FACADE = {"__init__", "__main__"}


def _layer_of(module: str) -> str | None:
    """'rotorstab.model.trim' -> 'model'; None for the façade or non-rotorstab modules."""
    parts = module.split(".")
    if parts[0] != "rotorstab" or len(parts) < 2:
        return None
    return parts[1] if parts[1] in LAYERS else None


def _imports(path: Path, rel: Path) -> list[tuple[str, int]]:
    tree = ast.parse(path.read_text(), filename=str(path))
    package = ".".join(("rotorstab", *rel.with_suffix("").parts[:-1]))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                name = ".".join([*base, node.module] if node.module else base)
            else:
                name = node.module or ""
            found.append((name, node.lineno))
    return found


def _modules() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py"))


def test_package_has_modules():
    # Guards the test itself: an empty walk would pass vacuously.
    assert len(_modules()) > 10


def _violations(path: Path, rel: Path) -> list[str]:
    """Every broken layering rule in one source file; ``rel`` is its place in the package."""
    own = rel.parts[0].removesuffix(".py")
    if own in FACADE:
        return []
    if own not in LAYERS:
        return [f"{rel}: not in a known layer; add it to docs/architecture.md"]
    problems = []
    for name, line in _imports(path, rel):
        target = _layer_of(name)
        if target is not None and LAYERS[target] > LAYERS[own]:
            problems.append(f"{rel}:{line} imports {name} ({target}) from the lower layer {own}")
        if name.split(".")[0] == "matplotlib" and own != "output":
            problems.append(f"{rel}:{line} imports matplotlib outside output/")
        if own == "cli" and name.split(".")[0] in {"numpy", "scipy"}:
            problems.append(f"{rel}:{line}: cli/ holds no numerics")
    return problems


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_respect_layers(path: Path):
    assert _violations(path, path.relative_to(PACKAGE)) == []


def test_checker_catches_violations(tmp_path: Path):
    # The checker itself must fail on each kind of violation (a test that cannot fail
    # is no test): floquet importing the model, relatively and absolutely, and
    # matplotlib in the model.
    bad = tmp_path / "probe.py"
    bad.write_text("from rotorstab.model import trim\nfrom ..model import x\n")
    assert len(_violations(bad, Path("floquet/probe.py"))) == 2
    bad.write_text("import matplotlib.pyplot as plt\n")
    assert _violations(bad, Path("model/probe.py"))
    assert _violations(bad, Path("output/probe.py")) == []
