"""Test-wide settings.

Under CI (the environment variable CI is set) hypothesis runs derandomized: the same
examples every run, so a landing is never decided by the luck of one draw. Local runs
keep exploring new examples, which is how new bugs are found.
"""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")
