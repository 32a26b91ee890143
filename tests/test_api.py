"""The public entry points: rotorstab.floquet is both the subpackage and the function."""

from __future__ import annotations

import importlib
import math

import numpy as np


def test_floquet_is_callable_and_a_package():
    import rotorstab
    import rotorstab.floquet.cheb as cheb  # a subpackage import must keep working

    system = rotorstab.PeriodicSystem.from_second_order(np.eye(1), [[0.2]], [[1.0]], 2 * math.pi)
    # y'' + 0.2 y' + y = 0: Re s = -0.1 exactly (an independent closed form).
    assert abs(rotorstab.floquet(system, "cheb", tol=1e-12).max_real_exponent + 0.1) < 1e-12
    from rotorstab.floquet import floquet as function

    assert function(system).max_real_exponent == rotorstab.floquet(system).max_real_exponent
    assert cheb is importlib.import_module("rotorstab.floquet.cheb")
    assert rotorstab.floquet.METHODS["cheb"] is cheb.ChebAuto


def test_the_command_line_and_the_package_load_no_numerics_until_used():
    # `rotorstab --help` and `--version` must be quick: the numerics (numpy, scipy,
    # matplotlib) are imported by the commands that compute, not by the package.
    import subprocess
    import sys

    code = (
        "import sys, rotorstab, rotorstab.cli\n"
        "heavy = [m for m in ('numpy', 'scipy', 'matplotlib') if m in sys.modules]\n"
        "assert not heavy, heavy\n"
        "assert callable(rotorstab.floquet) and 'numpy' in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)
