"""Floquet modes: resolved frequencies, damping ratios, names and tracking.

Independent values: the eigenvalues of the constant state matrix in hover (where
Φ = exp(2πA) exactly), the Mathieu characteristic exponent from its small-q series
(Abramowitz & Stegun 20.3.15), the single blade's rotating-frame frequencies for the
multi-blade families (ω_R, ω_R ± 1), and systems built uncoupled.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rotorstab import PeriodicSystem, floquet
from rotorstab.floquet.batch import direct_fourier_batch
from rotorstab.floquet.fourier import FourierSeries
from rotorstab.floquet.modes import floquet_modes, fourier_modes, mac
from rotorstab.model import RotorParameters, build_system, trim
from rotorstab.model.batch import ParameterStack, blade_series_batch, trim_batch
from rotorstab.model.modes import BLADE_COORDINATES, mode_names, rotor_modes
from rotorstab.sweep.tracking import PointModes, track_modes

TWO_PI = 2.0 * math.pi


def _hover_eigenvalues(system: PeriodicSystem) -> np.ndarray:
    assert system.is_constant
    return np.linalg.eigvals(system.state_matrix(0.0))


@pytest.mark.parametrize(
    ("p", "omega_zeta", "hinge"),
    [
        (1.15, 0.7, "flap-lag"),
        (1.3, 1.6, "lag-flap"),
        (1.8, 2.6, "flap-lag"),
        (1.0, 1.2, "lag-flap"),
    ],
)
def test_hover_frequencies_are_the_eigenvalues_of_a(p, omega_zeta, hinge):
    params = RotorParameters(mu=0.0, p=p, omega_zeta=omega_zeta, hinge=hinge)
    system = build_system(params, trim(params))
    result = floquet(system, "cheb", tol=1e-10)
    modes = rotor_modes(params, system, result)
    expected = np.sort(_hover_eigenvalues(system).imag)
    np.testing.assert_allclose(np.sort(modes.frequency), expected, rtol=0, atol=1e-12)
    # Above 1/rev the principal branch is off by whole revs; the resolved one is not.
    if np.abs(expected).max() > 0.5:
        assert not np.allclose(np.sort(result.exponents.imag), expected, atol=1e-3)
    s = result.exponents.real + 1j * modes.frequency
    np.testing.assert_allclose(modes.damping_ratio, -s.real / np.abs(s), rtol=1e-14)


def test_multiblade_hover_frequencies_and_families():
    """b = 4 in hover: each blade frequency ω_R appears as ω_R (collective, differential),
    ω_R + 1 (progressive) and |ω_R − 1| (regressive), all eigenvalues of the constant A."""
    blade = RotorParameters(mu=0.0, p=1.15, omega_zeta=0.7)
    one = build_system(blade, trim(blade))
    single = rotor_modes(blade, one, floquet(one, "cheb", tol=1e-10))
    rotating = {n: abs(f) for n, f in zip(single.names, single.frequency, strict=True)}
    params = RotorParameters(blades=4, mu=0.0, p=1.15, omega_zeta=0.7)
    system = build_system(params, trim(params), full_mbc=True)
    modes = rotor_modes(params, system, floquet(system, "cheb", tol=1e-10))
    np.testing.assert_allclose(
        np.sort(modes.frequency), np.sort(_hover_eigenvalues(system).imag), atol=1e-10
    )
    found = {}
    for name, f in zip(modes.names, modes.frequency, strict=True):
        found.setdefault(name, set()).add(round(abs(f), 8))
    for dof in ("flap", "lag"):
        w = rotating[dof]
        assert found[f"collective {dof}"] == {round(w, 8)}
        assert found[f"differential {dof}"] == {round(w, 8)}
        assert found[f"progressive {dof}"] == {round(w + 1, 8)}
        assert found[f"regressive {dof}"] == {round(abs(w - 1), 8)}


def test_mathieu_resolved_frequency_matches_the_series():
    """y'' + (a − 2q cos 2t) y = 0 (period π, Ω = 2): the solution is e^{iνt}P(t) with
    a = ν² + q²/(2(ν²−1)) + (5ν²+7)q⁴/(32(ν²−1)³(ν²−4)) + O(q⁶) (A&S 20.3.15). For
    ν = 1.5 the principal branch gives −0.5; the resolved frequency is ν."""
    nu, q = 1.5, 0.02
    n2 = nu * nu
    a = n2 + q * q / (2 * (n2 - 1)) + (5 * n2 + 7) * q**4 / (32 * (n2 - 1) ** 3 * (n2 - 4))
    system = PeriodicSystem.from_fourier(
        math.pi,
        mass=np.eye(1),
        damping=np.zeros((1, 1)),
        stiffness=FourierSeries(
            cos=np.array([[[a]], [[-2 * q]]]), sin=np.zeros((2, 1, 1)), period=math.pi
        ),
    )
    result = floquet(system, "cheb", tol=1e-12)
    modes = floquet_modes(system, result)
    assert np.allclose(np.abs(result.exponents.imag), 0.5, atol=1e-6)
    np.testing.assert_allclose(np.sort(np.abs(modes.frequency[0])), [nu, nu], rtol=0, atol=1e-9)
    assert np.all(np.abs(modes.harmonic[0]) == 1)


def _uncoupled(
    flap: tuple[float, float], lag: tuple[float, float], flap_cos: float = 0.2
) -> PeriodicSystem:
    """β and ζ decoupled: K = diag(k_β(t), k_ζ(t)), C = diag(c_β, c_ζ), period 2π."""
    kc = np.zeros((2, 2, 2))
    ks = np.zeros((2, 2, 2))
    kc[0] = np.diag([flap[0] ** 2, lag[0] ** 2])
    kc[1] = np.diag([flap_cos, 0.0])
    ks[1] = np.diag([0.0, 0.1])
    return PeriodicSystem.from_fourier(
        TWO_PI,
        mass=np.eye(2),
        damping=np.diag([flap[1], lag[1]]),
        stiffness=FourierSeries(cos=kc, sin=ks, period=TWO_PI),
    )


def test_names_of_pure_flap_and_pure_lag_modes():
    system = _uncoupled((1.2, 0.3), (0.7, 0.02))
    result = floquet(system, "cheb", tol=1e-11)
    modes = floquet_modes(system, result)
    names = mode_names(BLADE_COORDINATES, modes)[0]
    # The flap exponents are those of the flap equation alone.
    flap_only = PeriodicSystem.from_fourier(
        TWO_PI, mass=np.eye(1), damping=np.array([[0.3]]),
        stiffness=FourierSeries(cos=np.array([[[1.44]], [[0.2]]]), sin=np.zeros((2, 1, 1)),
                                period=TWO_PI),
    )  # fmt: skip
    flap_s = floquet(flap_only, "cheb", tol=1e-11).exponents
    for s, name, energy in zip(result.exponents, names, modes.energy[0], strict=True):
        is_flap = np.min(np.abs(flap_s - s)) < 1e-9
        assert name == ("flap" if is_flap else "lag")
        np.testing.assert_allclose(energy, [1.0, 0.0] if is_flap else [0.0, 1.0], atol=1e-12)


def test_batch_modes_equal_the_one_point_modes():
    points = [
        RotorParameters(p=1.15, omega_zeta=w, mu=mu) for w in (0.7, 1.4) for mu in (0.0, 0.35)
    ]
    stack = ParameterStack.from_parameters(points)
    series = blade_series_batch(stack, trim_batch(stack))
    damping = (series.damping_cos, series.damping_sin)
    stiffness = (series.stiffness_cos, series.stiffness_sin)
    batch = direct_fourier_batch(damping, stiffness, TWO_PI, 1e-10)
    stacked = fourier_modes(damping, stiffness, TWO_PI, batch.exponents, batch.vectors)
    names = mode_names(BLADE_COORDINATES, stacked)
    for j, params in enumerate(points):
        system = build_system(params, trim(params))
        one = rotor_modes(params, system, floquet(system, "cheb", tol=1e-10))
        np.testing.assert_allclose(stacked.frequency[j], one.frequency, atol=1e-8)
        assert names[j] == one.names
        np.testing.assert_allclose(stacked.energy[j], one.modes.energy[0], atol=1e-3)


def test_mac_is_one_for_scaled_vectors_and_zero_for_orthogonal():
    v = np.array([1.0 + 2j, -0.5j, 3.0])
    w = np.array([2j, 1.0, 0.0])
    w = w - (v.conj() @ w) / (v.conj() @ v) * v
    m = mac(np.array([v, w]), np.array([(0.3 - 4j) * v, w]))
    np.testing.assert_allclose(m, [[1.0, 0.0], [0.0, 1.0]], atol=1e-14)


def test_tracking_follows_two_modes_through_a_frequency_crossing():
    """Flap at 1.3/rev, lag swept from 1.11 to 1.49/rev through it, equal damping: at
    the crossing the exponents alone tie (either assignment moves them by the same
    distance); the MAC of the shapes keeps each track pure. (Away from 1/rev and
    1.5/rev, where a periodic system's frequency can lock to a half-harmonic.)"""
    points = []
    for w in np.linspace(1.11, 1.49, 20):
        system = _uncoupled((1.3, 0.05), (float(w), 0.05), flap_cos=0.0)
        result = floquet(system, "cheb", tol=1e-11)
        modes = floquet_modes(system, result)
        names = mode_names(BLADE_COORDINATES, modes)[0]
        points.append(PointModes(
            x=float(w), exponents=result.exponents, frequency=modes.frequency[0],
            damping_ratio=modes.damping_ratio[0], names=names, shapes=list(modes.shape[0]),
        ))  # fmt: skip
    tracks = track_modes(points)
    assert sorted(t.label for t in tracks) == ["flap", "lag"]
    for track in tracks:
        assert len(track.x) == 20
        assert set(track.names) == {track.label}
    lag = next(t for t in tracks if t.label == "lag")
    assert np.all(np.diff(lag.frequency) > 0)  # the lag frequency rises through the flap's


SWEEP_CASE = """\
name: modes-sweep
parameters:
  p: 1.15
  omega_zeta: [0.7, 1.4]
  mu: [0.0, 0.1, 0.2, 0.3]
  hinge: lag-flap
solver:
  tol: 1.0e-10
"""


def test_sweep_rows_carry_the_resolved_critical_mode(tmp_path):
    """points.csv's critical columns: in hover the eigenvalues of A, in forward flight
    the one-point path's modes; the batched rows equal the one-point rows."""
    from rotorstab.sweep.case import parse_case
    from rotorstab.sweep.point import PARAMETER_COLUMNS, evaluate_point_full
    from rotorstab.sweep.runner import run_sweep

    case = parse_case(SWEEP_CASE)
    result = run_sweep(case, tmp_path / "out", workers=1)
    rows = list(result.points)
    assert len(rows) == 8
    for row in rows:
        params = RotorParameters(p=1.15, omega_zeta=row["omega_zeta"], mu=row["mu"],
                                 hinge="lag-flap")  # fmt: skip
        system = build_system(params, trim(params))
        result_one = floquet(system, "cheb", tol=1e-10)
        if row["mu"] == 0.0:
            lam = _hover_eigenvalues(system)
            top = lam[np.argmax(lam.real)]
            assert row["critical_frequency"] == pytest.approx(abs(top.imag), abs=1e-10)
            assert row["critical_damping_ratio"] == pytest.approx(-top.real / abs(top), abs=1e-10)
        point = {k: row[k] for k in PARAMETER_COLUMNS}  # the grid point, not its outputs
        one_row, _ = evaluate_point_full(point, "cheb", 1e-10, {}, False)
        assert row["critical_mode"] == one_row["critical_mode"] == "lag"
        assert row["critical_frequency"] == pytest.approx(one_row["critical_frequency"], abs=1e-8)
        modes = rotor_modes(params, system, result_one)
        j = int(np.argmax(result_one.exponents.real))
        assert row["critical_frequency"] == pytest.approx(abs(modes.frequency[j]), abs=1e-8)
    exponents = list(result.exponents)
    assert {e["mode"] for e in exponents} == {"flap", "lag"}
    for e in exponents:
        s = complex(e["real"], e["frequency"])
        assert e["damping_ratio"] == pytest.approx(-s.real / abs(s), rel=1e-12)
        assert (e["frequency"] - e["imag"]) == pytest.approx(round(e["frequency"] - e["imag"]))

    from rotorstab.sweep.tracking import line_tracks

    lines = line_tracks(result)
    assert [line.fixed for line in lines] == [{"omega_zeta": 0.7}, {"omega_zeta": 1.4}]
    for line in lines:
        assert sorted(t.label for t in line.tracks) == ["flap", "lag"]
        assert all(t.x == [0.0, 0.1, 0.2, 0.3] for t in line.tracks)


@pytest.mark.parametrize("blades", [1, 3, 4])
def test_dynamic_inflow_modes_are_named_inflow_and_the_blades_as_without_it(blades):
    # With σ → 0 the wake decouples: three modes live in the inflow states alone, and
    # the blade modes are the uniform-inflow system's, with the same names.
    coupled = RotorParameters(blades=blades, mu=0.2, sigma=1e-10, inflow="pitt-peters")
    system = build_system(coupled, trim(coupled))
    names = list(rotor_modes(coupled, system, floquet(system, "cheb", tol=1e-10)).names)
    assert names.count("inflow") == 3
    uniform = RotorParameters(blades=blades, mu=0.2, sigma=1e-10)
    plain = build_system(uniform, trim(uniform), full_mbc=True)
    expected = list(rotor_modes(uniform, plain, floquet(plain, "cheb", tol=1e-10)).names)
    assert sorted(n for n in names if n != "inflow") == sorted(expected)
