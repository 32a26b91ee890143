"""`rotorstab compare` with hill (a searched setting) and averaged (its error instead)."""

from __future__ import annotations

from rotorstab.floquet import floquet
from rotorstab.output.compare_report import format_table
from rotorstab.sweep.compare import CompareSpec, rotor_system, run_compare


def test_hill_gets_a_setting_and_averaged_its_error():
    spec = CompareSpec(methods=("hill", "averaged"), blades=(3,), digits=(4,), min_time=0.0)
    rows, refs = run_compare(spec)
    by_method = {r.method: r for r in rows}
    assert set(by_method) == {"hill", "averaged"} and len(rows) == 2  # one pass each
    hill = by_method["hill"]
    assert hill.setting.startswith("harmonics=") and hill.reached
    assert hill.error <= hill.threshold
    avg = by_method["averaged"]
    assert avg.setting == "approximate" and avg.reached
    # Its error is that of the averaged system against the independent reference.
    system = rotor_system(spec.rotor, 3, spec.mus[0])
    value = floquet(system, "averaged").max_real_exponent
    assert avg.max_real_exponent == value
    assert avg.error == abs(value - refs[0].max_real_exponent) > 0
    table = format_table(rows, refs)
    assert f"err {avg.error:.1e}" in table and "hill" in table
