"""The public entry points: rotorstab.floquet is both the subpackage and the function."""

from __future__ import annotations

import importlib
import math
import os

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


def test_single_threaded_blas_limits_scipy_s_own_blas_too():
    # scipy ships an OpenBLAS of its own beside numpy's; the limit made before scipy.linalg
    # was imported left scipy's (every LAPACK call here) multi-threaded.
    import subprocess
    import sys

    code = (
        "from rotorstab.floquet import single_threaded_blas\n"
        "with single_threaded_blas():\n"
        "    pass\n"
        "import scipy.linalg\n"
        "from threadpoolctl import threadpool_info\n"
        "with single_threaded_blas():\n"
        "    blas = [i for i in threadpool_info() if i['user_api'] == 'blas']\n"
        "assert len(blas) >= 1 and all(i['num_threads'] == 1 for i in blas), blas\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def test_scipy_loaded_inside_a_block_is_limited_there_and_restored_after():
    # The limit no longer imports scipy.linalg (0.3 s): a block that loads it (the
    # LAPACK calls of the multi-blade path, an integrator) must still hold scipy's own
    # OpenBLAS to one thread, and put it back as it was when the block ends.
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from threadpoolctl import threadpool_info\n"
        "from rotorstab.floquet import single_threaded_blas\n"
        "from rotorstab.floquet.lapack import solve_transposed\n"
        "import numpy as np\n"
        "with single_threaded_blas():\n"
        "    assert 'scipy.linalg' not in sys.modules\n"
        "    solve_transposed(np.eye(3), np.ones((3, 1)))\n"
        "    assert 'scipy.linalg' in sys.modules\n"
        "    inside = [i for i in threadpool_info() if i['user_api'] == 'blas']\n"
        "after = {i['filepath']: i['num_threads'] for i in threadpool_info()\n"
        "         if i['user_api'] == 'blas'}\n"
        "import os\n"
        "assert len(inside) == 2, inside  # numpy's and scipy's\n"
        "assert all(i['num_threads'] == 1 for i in inside), inside\n"
        "assert all(n == os.cpu_count() for n in after.values()), after\n"
    )
    env = {**os.environ, "OPENBLAS_NUM_THREADS": str(os.cpu_count())}
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120, env=env)


def test_a_single_blade_sweep_never_imports_scipy(tmp_path):
    # Everything a single-blade batched sweep computes is numpy's: importing scipy.linalg
    # for the thread limit alone cost every such run 0.3 s before its first point.
    import subprocess
    import sys

    case = tmp_path / "case.yaml"
    case.write_text("parameters:\n  p: [1.1, 1.2]\n  omega_zeta: [0.7, 1.4]\n  mu: 0.3\n")
    code = (
        "import sys\n"
        "from pathlib import Path\n"
        "from rotorstab.sweep.case import load_case\n"
        "from rotorstab.sweep.runner import run_sweep\n"
        f"result = run_sweep(load_case(Path({str(case)!r})), Path({str(tmp_path / 'out')!r}),"
        " workers=1)\n"
        "assert sum(result.counts.values()) == 4, result.counts\n"
        "loaded = sorted(m for m in sys.modules if m.split('.')[0] == 'scipy')\n"
        "assert not loaded, loaded[:5]\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def test_help_on_the_callable_package_documents_the_call_not_every_class():
    # help(rotorstab.floquet) rendered 29 kB, the function's documentation buried under
    # the pages of every class the package re-exports.
    import pydoc

    import rotorstab
    from rotorstab.floquet import FloquetResult, PeriodicSystem, floquet

    text = pydoc.render_doc(rotorstab.floquet, renderer=pydoc.plaintext)
    assert len(text) < 8000, len(text)
    functions = text.index("\nFUNCTIONS\n")
    assert text.index("floquet(system", functions) < text.index("method_names()", functions)
    for line in floquet.__doc__.strip().splitlines()[:12]:
        assert line.strip() in text
    assert "class PeriodicSystem" not in text and "class FloquetResult" not in text
    # The classes are still there, one help() away, and importable from the package.
    assert "class PeriodicSystem" in pydoc.render_doc(PeriodicSystem, renderer=pydoc.plaintext)
    assert FloquetResult is rotorstab.FloquetResult


def test_a_one_point_sweep_loads_neither_matplotlib_nor_the_blade_package(tmp_path):
    # A one-point sweep draws no figure and has no blade: importing matplotlib and the
    # finite-element package (scipy.sparse, scipy.optimize) cost it 1.2 s of its 1.8 s.
    import subprocess
    import sys

    case = tmp_path / "one.yaml"
    case.write_text("name: one\nparameters: {p: 1.2, omega_zeta: 1.2, mu: 0.4}\n")
    code = (
        "import sys\n"
        "from rotorstab.cli import main\n"
        f"sys.argv = ['rotorstab', 'sweep', {str(case)!r}, '--out', {str(tmp_path / 'o')!r},"
        " '-q', '--no-cache']\n"
        "try:\n"
        "    main()\n"
        "except SystemExit as exc:\n"
        "    assert not exc.code, exc.code\n"
        "loaded = [m for m in ('matplotlib', 'rotorstab.blade') if m in sys.modules]\n"
        "assert not loaded, loaded\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=300)
    assert (tmp_path / "o" / "points.csv").read_text().count("\n") == 2
