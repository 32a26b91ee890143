"""The ``>>>`` examples in the package's docstrings are run, so they cannot go stale."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import rotorstab

MODULES = sorted(
    name
    for _, name, _ in pkgutil.walk_packages(rotorstab.__path__, "rotorstab.")
    if not name.endswith("__main__")
)


def test_there_are_examples_to_run():
    finder = doctest.DocTestFinder()
    found = sum(
        len([t for t in finder.find(importlib.import_module(m)) if t.examples]) for m in MODULES
    )
    assert found >= 5


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.failed == 0
