"""``rotorstab compare``: the method comparison of Wu & Sinha (1994) (Tables 1-2, Figs. 2-4).

Small comparisons (one or two blade counts, two or three methods) run in-process through
typer's CliRunner; every row's setting is re-run here and checked against an independent
reference (dop853 at rtol = atol = 1e-12 on a freshly built system). The default
comparison's b = 5 rotor with every method of Wu & Sinha (1994) is marked slow.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rotorstab.cli import app
from rotorstab.floquet import METHODS, floquet
from rotorstab.model import RotorParameters, build_system, trim
from rotorstab.sweep.compare import (
    COMPARE_COLUMNS,
    DEFAULT_METHODS,
    INTEGRATOR_RTOLS,
    CompareSpec,
    cheapest,
    correct_digits_threshold,
    is_chebyshev,
    reference_exponent,
    rotor_system,
    run_compare,
)

runner = CliRunner()


def _independent_reference(blades: int, mu: float, **rotor: object) -> float:
    params = RotorParameters(**rotor).replace(blades=blades, mu=mu)
    system = build_system(params, trim(params), full_mbc=True)
    return floquet(system, "dop853", tol=1e-10, rtol=1e-12, atol=1e-12).max_real_exponent


def _rerun(row: dict[str, str], **rotor: object) -> float:
    """The row's largest real exponent, recomputed from its setting."""
    params = RotorParameters(**rotor).replace(blades=int(row["blades"]), mu=float(row["mu"]))
    system = build_system(params, trim(params), full_mbc=True)
    # "terms=16" or "rtol=atol=5.62e-07": the label is the exact value used.
    name, value = row["setting"].split("=", 1)[0], row["setting"].rsplit("=", 1)[1]
    if name == "terms":
        kwargs = {"tol": 1e-6, "terms": int(value), "subintervals": 1}
    else:
        rtol = float(value)
        kwargs = {"tol": rtol, "rtol": rtol, "atol": rtol, "passes": row["passes"]}
    return floquet(system, row["method"], **kwargs).max_real_exponent


def _read(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    with path.open(newline="") as handle:
        reader = csv.DictReader(handle)
        return list(reader.fieldnames or []), list(reader)


def _check_rows(rows: list[dict[str, str]], **rotor: object) -> None:
    refs: dict[tuple[int, float], float] = {}
    for row in rows:
        key = (int(row["blades"]), float(row["mu"]))
        if key not in refs:
            refs[key] = _independent_reference(*key, **rotor)
        ref = refs[key]
        assert abs(float(row["reference"]) - ref) < 1e-11
        assert row["setting"] != "not reached", row
        threshold = correct_digits_threshold(ref, int(row["digits"]))
        value = _rerun(row, **rotor)
        assert value == pytest.approx(float(row["max_real_exponent"]), abs=1e-13)
        assert abs(value - ref) <= threshold, row
        assert float(row["seconds"]) > 0 and int(row["repeats"]) >= 3


def test_compare_small_run_reaches_the_claimed_digits(tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    result = runner.invoke(
        app,
        ["compare", "--blades", "1", "--digits", "4,7", "--methods", "cheb,rk45", "-o", str(out)],
    )
    assert result.exit_code == 0, result.output
    columns, rows = _read(out / "compare.csv")
    assert columns == COMPARE_COLUMNS
    assert {"method", "passes", "blades", "mu", "digits", "setting", "max_real_exponent",
            "error", "seconds"} <= set(columns)  # fmt: skip
    # cheb (one pass) + rk45 single + rk45 n, at 4 and 7 digits.
    assert [(r["method"], r["passes"], r["digits"]) for r in rows] == [
        ("cheb", "single", "4"), ("rk45", "single", "4"), ("rk45", "n", "4"),
        ("cheb", "single", "7"), ("rk45", "single", "7"), ("rk45", "n", "7"),
    ]  # fmt: skip
    _check_rows(rows)
    png = (out / "compare.png").read_bytes()
    assert png.startswith(b"\x89PNG") and len(png) > 5000
    record = json.loads((out / "run.json").read_text())
    assert record["command"][:2] == ["rotorstab", "compare"]
    assert record["spec"]["methods"] == ["cheb", "rk45"]
    assert record["versions"]["numpy"] and record["platform"]["cpu_count"]
    # The table: one block per digit count, times relative to cheb.
    out_text = result.stdout
    assert "4 correct digits" in out_text and "7 correct digits" in out_text
    assert "ratio to cheb" in out_text
    header = next(line for line in out_text.splitlines() if line.lstrip().startswith("blades"))
    assert header.split()[:4] == ["blades", "FTM", "reference", "nu"]
    assert "rk45 single" in header and "rk45 n" in header
    body = [line for line in out_text.splitlines() if line.split()[:2] == ["1", "4"]]
    assert len(body) == 2 and all("(1.0)" in line for line in body)
    # Progress on stderr, one line per row measured.
    assert result.stderr.count("digits: ") == 6
    assert "[6/6]" in result.stderr


def test_compare_quiet_two_rotors_and_several_mu(tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    result = runner.invoke(
        app,
        ["compare", "-q", "--blades", "1,3", "--mu", "0.2,0.4", "--digits", "4",
         "--methods", "cheb-direct,lsoda", "--passes", "single", "--out", str(out)],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert result.stderr == ""
    _, rows = _read(out / "compare.csv")
    assert len(rows) == 2 * 2 * 2
    assert {r["states"] for r in rows} == {"4", "12"}  # the full MBC system for b = 3
    _check_rows(rows)
    assert "ratio to cheb-direct" in result.stdout
    assert (out / "compare.png").stat().st_size > 5000


def test_case_file_gives_the_rotor(tmp_path: Path) -> None:
    case = tmp_path / "rotor.yaml"
    case.write_text("name: other\nparameters:\n  p: 1.1\n  mu: [0.3]\n  gamma: 6.0\n")
    out = tmp_path / "cmp"
    result = runner.invoke(
        app, ["compare", str(case), "--methods", "cheb", "--digits", "4", "-q", "-o", str(out)]
    )
    assert result.exit_code == 0, result.output
    _, rows = _read(out / "compare.csv")
    # blades not named in the file: Wu & Sinha's 1, 3, 4, 5; mu from the file.
    assert [(r["blades"], r["mu"]) for r in rows] == [("1", "0.3"), ("3", "0.3"),
                                                      ("4", "0.3"), ("5", "0.3")]  # fmt: skip
    _check_rows(rows, p=1.1, gamma=6.0)


def test_case_file_sweeping_another_parameter_is_refused(tmp_path: Path) -> None:
    case = tmp_path / "sweep.yaml"
    case.write_text("parameters:\n  p: [1.0, 1.2]\n")
    result = runner.invoke(app, ["compare", str(case)])
    assert result.exit_code == 2
    assert "p (2 values)" in result.stderr and len(result.stderr.strip().splitlines()) == 1


def test_unknown_method_exits_2_listing_the_valid_names() -> None:
    result = runner.invoke(app, ["compare", "--methods", "cheb,euler"])
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "'euler'" in lines[0]
    assert all(name in lines[0] for name in METHODS)


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--blades", "0"], "blades"),
        (["--blades", "one"], "--blades"),
        (["--digits", "x"], "--digits"),
        (["--digits", "0"], "digits"),
        (["--mu", "1.2"], "mu"),
        (["--mu", "nan"], "--mu"),
        (["--passes", "double"], "passes"),
        (["--methods", "cheb,,rk45"], "--methods"),
    ],
)
def test_bad_list_values_exit_2_in_one_line(args: list[str], words: str) -> None:
    result = runner.invoke(app, ["compare", *args])
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rotorstab: error: ") and words in lines[0]


def test_search_confirms_with_the_next_tighter_setting() -> None:
    system = rotor_system(RotorParameters(), 1, 0.4)
    ref = reference_exponent(system, 1, 0.4).max_real_exponent
    threshold = correct_digits_threshold(ref, 5)
    found = cheapest(system, "rk45", "single", ref, 5)
    assert found is not None
    assert found.kwargs["rtol"] == INTEGRATOR_RTOLS[found.index]
    tighter = INTEGRATOR_RTOLS[found.index + 1]
    value = floquet(system, "rk45", tol=tighter, rtol=tighter, atol=tighter).max_real_exponent
    assert abs(found.value - ref) <= threshold and abs(value - ref) <= threshold
    # Starting the walk elsewhere (as for N-pass or more digits) finds the same setting.
    for start in (0, found.index - 3, found.index + 3):
        again = cheapest(system, "rk45", "single", ref, 5, start=start)
        assert again is not None and abs(again.value - ref) <= threshold
    assert cheapest(system, "rk45", "single", ref, 5, start=found.index).index == found.index


def test_reference_methods_agree_across_blades_and_mu() -> None:
    # Measured to 1.2e-14 for b = 1..5, mu = 0..0.5; checked here on a spread of them.
    for blades, mu in ((1, 0.0), (2, 0.5), (3, 0.4), (5, 0.3)):
        ref = reference_exponent(rotor_system(RotorParameters(), blades, mu), blades, mu)
        assert ref.check < 1e-12
        assert ref.states == 4 * blades


@pytest.mark.slow
def test_default_methods_on_the_five_blade_rotor() -> None:
    spec = CompareSpec(blades=(5,), digits=(4, 7), min_time=0.0)
    assert spec.methods == DEFAULT_METHODS
    rows, refs = run_compare(spec)
    cheb = sum(is_chebyshev(m) for m in DEFAULT_METHODS)
    # 2 digit counts × (one row per Chebyshev method, two pass schemes per integrator)
    assert len(rows) == 2 * (cheb + 2 * (len(DEFAULT_METHODS) - cheb))
    ref = _independent_reference(5, 0.4)
    assert abs(refs[0].max_real_exponent - ref) < 1e-11
    _check_rows([{k: str(v) for k, v in r.as_dict().items()} for r in rows])


def test_full_period_integrates_over_the_revolution(tmp_path: Path) -> None:
    rows = {}
    for flag in ([], ["--full-period"]):
        out = tmp_path / ("full" if flag else "fundamental")
        result = runner.invoke(
            app,
            ["compare", "-q", "--blades", "3", "--digits", "4", "--methods", "cheb-direct",
             "-o", str(out), *flag],
        )  # fmt: skip
        assert result.exit_code == 0, result.output
        rows[bool(flag)] = _read(out / "compare.csv")[1][0]
        assert json.loads((out / "run.json").read_text())["spec"]["full_period"] is bool(flag)
    # Same exponent; three times the interval needs more terms.
    assert float(rows[True]["reference"]) == pytest.approx(
        float(rows[False]["reference"]), abs=1e-12
    )
    terms = {k: int(r["setting"].split("=")[1]) for k, r in rows.items()}
    assert terms[True] > terms[False]
