"""``rotorstab compare``: fair defaults, interleaved repeatable timing, Ctrl-C keeps rows.

No timing is asserted (the machine's load decides those); what is checked is the
structure that makes timings comparable and the bookkeeping around them.
"""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from rotorstab.cli import main
from rotorstab.floquet import METHODS
from rotorstab.output.compare_report import format_table, speedups
from rotorstab.sweep import compare as compare_module
from rotorstab.sweep.compare import (
    DEFAULT_METHODS,
    CompareInterrupted,
    CompareSpec,
    count_rows,
    is_single_pass,
    run_compare,
)
from rotorstab.sweep.timing import interleaved


def test_the_default_set_has_every_registered_integrator_but_radau():
    # dop853 was left out although it is the fastest scipy integrator on these rotors.
    integrators = {m for m in METHODS if not is_single_pass(m)}  # solve_ivp methods
    assert integrators - set(DEFAULT_METHODS) == {"radau"}


def test_interleaved_rounds_run_every_function_once_per_round_in_rotated_order():
    calls: list[str] = []
    fns = [lambda k=k: calls.append(k) for k in "abc"]
    timings = interleaved(fns, 0.0, min_rounds=6, max_rounds=6)
    # The first three calls choose the calls per measurement; then rounds follow.
    rounds = calls[3:]
    per_call = [t.runs // 6 for t in timings]
    assert all(n >= 1 for n in per_call)
    assert all(rounds.count(k) == 6 * n for k, n in zip("abc", per_call, strict=True))
    assert [t.runs for t in timings] == [6 * n for n in per_call]
    firsts = []
    position = 0
    for _ in range(6):
        firsts.append(rounds[position])
        position += sum(per_call)
    assert firsts == ["a", "b", "c", "a", "b", "c"]  # no function always runs first
    assert all(t.low <= t.median <= t.high for t in timings)


def test_rows_report_median_and_spread_and_the_table_the_ratios(tmp_path: Path):
    spec = CompareSpec(
        methods=("cheb-direct", "rk45", "dop853"), blades=(1,), digits=(4,), passes=("single",),
        min_time=0.0,
    )  # fmt: skip
    rows, refs = run_compare(spec)
    assert len(rows) == count_rows(spec) == 3
    for row in rows:
        assert row.reached and row.seconds_min <= row.seconds <= row.seconds_max
        assert row.repeats >= 5
    cheb = next(r for r in rows if r.method == "cheb-direct")
    integrators = [r for r in rows if r.method != "cheb-direct"]
    fastest = min(integrators, key=lambda r: r.seconds)
    rk45 = next(r for r in rows if r.method == "rk45")
    (line,) = speedups(rows, refs)
    assert f"{fastest.seconds / cheb.seconds:.1f}x faster than the fastest integrator" in line
    assert f"({fastest.method} single)" in line
    assert f"{rk45.seconds / cheb.seconds:.1f}x than rk45 single" in line
    table = format_table(rows, refs)
    assert "median time" in table and "round-to-round spread" in table


def test_ctrl_c_keeps_the_finished_rotors_and_exits_130(tmp_path: Path, monkeypatch, capsys):
    real = compare_module.reference_exponent
    seen = []

    def interrupt_the_second(*args, **kwargs):
        seen.append(1)
        if len(seen) == 2:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(compare_module, "reference_exponent", interrupt_the_second)
    spec = CompareSpec(methods=("cheb-direct",), blades=(1, 3), digits=(4,), min_time=0.0)
    with pytest.raises(CompareInterrupted) as info:
        run_compare(spec)
    assert [r.blades for r in info.value.rows] == [1] and len(info.value.references) == 1

    seen.clear()
    out = tmp_path / "cmp"
    args = ["compare", "--methods", "cheb-direct", "--blades", "1,3", "--digits", "4"]
    with pytest.raises(SystemExit) as exit_info:
        main([*args, "--out", str(out)])
    assert exit_info.value.code == 130
    with (out / "compare.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [row["blades"] for row in rows] == ["1"]
    err = capsys.readouterr().err
    assert "interrupted; 1 rows of 1 rotors written" in err
    assert "2 rows on 2 rotors" in err and "at least" in err  # the up-front estimate
