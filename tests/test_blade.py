"""The rotating-blade finite element against exact and published spectra.

Independent values: the Euler-Bernoulli cantilever's (β_n L)² (exact roots of
cos βL cosh βL = -1), the uniform rotating cantilever at nondimensional speed 12
(published: 13.1702, 37.6031, 79.6145, e.g. Wright et al. 1982), exact torsion and axial
rods, rigid flapping and lagging of a hinged blade with offset e, the lag = flap - Ω²
identity of a uniform isotropic blade, pitch invariances, and Magari, Shultz & Murthy
(1988): the WADC S-5 propeller (their Table 2) and the transfer-matrix frequencies of
their single-load-path blade (Table 5).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from rotorstab.blade import DEFAULT_ELEMENTS, Blade, build_model, fan, natural_modes
from rotorstab.errors import ConfigError
from rotorstab.sweep.blade_file import load_blade

CONFIGS = __import__("pathlib").Path(__file__).resolve().parents[1] / "configs"


def uniform(
    lam: float = 12.0,
    *,
    ei_lag: float = 4.0,
    root: float = 0.0,
    condition: str = "cantilever",
    collective: float = 0.0,
    **tables: float,
) -> Blade:
    """Unit blade (R = m = EI_flap = 1) at Ω = lam rad/s (nondimensional speed lam)."""
    stations = {"r": np.array([0.0, 1.0]), "mass": np.ones(2), "ei_flap": np.ones(2),
                "ei_lag": np.full(2, ei_lag)}  # fmt: skip
    stations |= {key: np.full(2, value) for key, value in tables.items()}
    rpm = lam * 30 / math.pi if lam > 0 else 100.0  # nominal; rpm=0 asked for explicitly
    return Blade("uniform", 1.0, root, rpm, condition, stations, collective)


def frequencies(blade: Blade, rpm: float | None = None, count: int = 6, **kw) -> tuple:
    modes = natural_modes(build_model(blade, **kw), blade.rpm if rpm is None else rpm, count)
    return modes.omega, modes.types


def by_type(blade: Blade, kind: str, count: int = 3, rpm: float | None = None) -> np.ndarray:
    omega, types = frequencies(blade, rpm, 10 * count)
    return np.array([w for w, t in zip(omega, types, strict=True) if t == kind][:count])


def test_rotating_cantilever_published_values():
    # Uniform cantilever, no root offset, Ω √(m L⁴/EI) = 12: first three flap modes.
    flap = by_type(uniform(12.0), "flap")
    np.testing.assert_allclose(flap, [13.1702, 37.6031, 79.6145], rtol=5e-6)


def test_nonrotating_cantilever_exact_roots():
    roots = [brentq(lambda b: math.cos(b) * math.cosh(b) + 1, a, a + 1.5)
             for a in (1.5, 4.0, 7.5, 10.5, 13.5, 16.8)]  # fmt: skip
    flap = by_type(uniform(0.0, ei_lag=7.0), "flap", 6, rpm=0.0)
    np.testing.assert_allclose(flap, np.square(roots), rtol=5e-6)  # h⁴: 3.7e-6 in the 6th


def test_torsion_and_axial_rods_exact():
    # Uniform, untwisted: torsion ω² = ((2n-1)π/2)² GJ/(m k²) + Ω² (propeller moment of a
    # thin section), axial ω² = ((2n-1)π/2)² EA/m - Ω² (centrifugal softening).
    lam = 3.0
    blade = uniform(lam, ei_lag=1e4, gj=2.0, inertia_radius=0.1, ea=5.0)
    n = np.arange(1, 4)
    base = ((2 * n - 1) * math.pi / 2) ** 2
    np.testing.assert_allclose(by_type(blade, "torsion"), np.sqrt(base * 200.0 + lam**2), rtol=1e-8)
    np.testing.assert_allclose(by_type(blade, "axial"), np.sqrt(base * 5.0 - lam**2), rtol=1e-8)


@pytest.mark.parametrize("e", [0.0, 0.05, 0.2])
def test_hinged_blade_rigid_flap_and_lag(e):
    # A stiff blade hinged at x = e R: rigid flapping p² = 1 + 3e/(2(1-e)) and lagging
    # ω_ζ² = 3e/(2(1-e)) per rev, whatever Ω. EI = 10⁶ m Ω² R⁴ leaves an elastic part
    # of ~1e-8 (and shows the energy-sum eigenvalues: qᵀ K q alone is off by 1e-2).
    blade = uniform(10.0, ei_lag=1e8, root=e, condition="hinged", ei_flap=1e8)
    omega, types = frequencies(blade, count=2)
    per_rev2 = dict(zip(types, (omega / 10.0) ** 2, strict=True))
    assert per_rev2["flap"] == pytest.approx(1 + 1.5 * e / (1 - e), rel=1e-6)
    assert per_rev2["lag"] == pytest.approx(1.5 * e / (1 - e), rel=1e-6, abs=1e-7)
    flap_only = uniform(10.0, ei_lag=1e8, root=e, condition="flap-hinge", ei_flap=1e8)
    omega, types = frequencies(flap_only, count=1)
    assert types == ["flap"] and (omega[0] / 10) ** 2 == pytest.approx(
        1 + 1.5 * e / (1 - e), rel=1e-6
    )


@pytest.mark.parametrize(("e", "precone"), [(0.0, 0.1), (0.1, 0.05), (0.2, -0.2)])
def test_coned_hinged_blade_rigid_flap(e, precone):
    # Rigid flapping about a hinge at e R along the coned axis (horizontally e R cos β_p):
    # the centrifugal moment's slope gives p² = cos 2β_p + cos²β_p · 3e/(2(1-e)).
    stations = {"r": np.array([0.0, 1.0]), "mass": np.ones(2), "ei_flap": np.full(2, 1e8),
                "ei_lag": np.full(2, 1e8)}  # fmt: skip
    blade = Blade("coned", 1.0, e, 100.0, "flap-hinge", stations, precone=precone)
    modes = natural_modes(build_model(blade), blade.rpm, 1)
    expected = math.cos(2 * precone) + math.cos(precone) ** 2 * 1.5 * e / (1 - e)
    assert modes.types == ["flap"] and modes.per_rev[0] ** 2 == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize(
    ("lam", "root", "condition"),
    [(12.0, 0.0, "cantilever"), (5.0, 0.15, "cantilever"), (8.0, 0.1, "hinged")],
)
def test_lag_is_flap_minus_omega_squared(lam, root, condition):
    # Isotropic uniform section: the in-plane equation is the flap equation less m Ω² v.
    blade = uniform(lam, ei_lag=1.0, root=root, condition=condition)
    flap, lag = by_type(blade, "flap"), by_type(blade, "lag")
    np.testing.assert_allclose(lag**2, flap**2 - lam**2, rtol=1e-9, atol=1e-9 * lam**2)


def test_isotropic_section_does_not_feel_pitch():
    # EI_flap = EI_lag: the pitch angle turns nothing that matters, rotating or not.
    plain = frequencies(uniform(6.0, ei_lag=1.0), count=8)[0]
    for collective in (0.3, -1.1):
        pitched = frequencies(uniform(6.0, ei_lag=1.0, collective=collective), count=8)[0]
        np.testing.assert_allclose(pitched, plain, rtol=1e-10)


def test_quarter_turn_swaps_flap_and_lag_stiffness_at_rest():
    # At Ω = 0 a section turned by 90° is the unturned one with EI_flap and EI_lag swapped.
    turned = uniform(0.0, ei_lag=3.0, collective=math.pi / 2)
    swapped = uniform(0.0, ei_lag=1 / 3.0)  # EI scaled by 1/3: frequencies by 1/√3
    a = frequencies(turned, rpm=0.0, count=8)[0]
    b = frequencies(swapped, rpm=0.0, count=8)[0] * math.sqrt(3.0)
    np.testing.assert_allclose(a, b, rtol=1e-10)


# Magari, Shultz & Murthy 1988, Table 2 (WADC S-5, Hz): rpm -> (FEM, TMM) per mode, and
# the measured first (and second) modes at 1567, 2609 and 3583 rpm.
S5_FEM_TMM = {
    1567: [(40.79, 40.96), (109.32, 109.22), (279.95, 279.79)],
    1589: [(41.31, 41.35), (109.97, 109.77), (280.62, 280.47)],
    2609: [(60.16, 60.07), (139.65, 139.52), (319.38, 319.40)],
    2614: [(60.44, 60.16), (139.47, 139.68), (319.59, 319.62)],
    3583: [(78.27, 78.34)],
}
S5_MEASURED = {1567: [40.08, 107.53], 2609: [58.73, 137.02], 3583: [76.52]}


def test_s5_propeller_table_2():
    model = build_model(load_blade(CONFIGS / "s5-blade.yaml"))
    # The paper's own FEM-vs-experiment differences are 1.7 to 2.4 %: the smallest bounds
    # our distance from its FEM and transfer-matrix values in every row.
    bound = min(abs(f - m) / m for rpm, measured in S5_MEASURED.items()
                for (f, _), m in zip(S5_FEM_TMM[rpm], measured, strict=False))  # fmt: skip
    assert bound == pytest.approx(0.0166, abs=1e-3)
    for rpm, rows in S5_FEM_TMM.items():
        hz = natural_modes(model, rpm, 3).hz
        for mine, (fem, tmm) in zip(hz, rows, strict=False):
            assert abs(mine - fem) / fem < bound and abs(mine - tmm) / tmm < bound
        for mine, measured in zip(hz, S5_MEASURED.get(rpm, []), strict=False):
            assert abs(mine - measured) / measured < 0.03  # as the paper's FEM: 1.7-2.4 %


def table3_blade(rpm: float = 360.0) -> Blade:
    """Magari et al. 1988 Table 3, single load path, in their inch-pound units."""
    m = 0.0015
    stations = {"r": np.array([0.0, 260.0])} | {
        key: np.full(2, value)
        for key, value in dict(
            mass=m,
            ei_flap=0.2977e8,
            ei_lag=10e8,
            gj=0.2e8,
            ea=1e9,
            mass_offset=-0.6,
            inertia_radius=math.sqrt(0.04 / m),
            inertia_radius_flap=math.sqrt(0.8945e-4 / m),
        ).items()
    }
    return Blade("table3", 260.0, 0.0, rpm, "cantilever", stations, math.radians(15.026))


def test_single_load_path_blade_table_5_bending():
    # Their transfer-matrix (exact) frequencies at 360 rpm, rad/s, bending modes: we agree
    # to 1e-4 (their FEM to 2e-3). Their torsion modes (138.29, 402.55) come out 1.8 %
    # higher here: Table 3, not fully legible in our copy, leaves the section inertia uncertain.
    tmm = {"flap": [36.7738, 104.9309, 202.4001, 336.3352, 507.5868],
           "lag": [48.1092, 280.5927]}  # fmt: skip
    for kind, values in tmm.items():
        np.testing.assert_allclose(by_type(table3_blade(), kind, len(values)), values, rtol=2e-4)


@pytest.mark.parametrize("name", ["uniform", "s5", "table3", "hingeless"])
def test_default_mesh_converged_to_1e_4(name):
    blade = {"uniform": lambda: uniform(12.0, gj=100.0, ea=1e6, inertia_radius=0.05),
             "s5": lambda: load_blade(CONFIGS / "s5-blade.yaml"),
             "table3": table3_blade,
             "hingeless": lambda: load_blade(CONFIGS / "hingeless-blade.yaml")}[name]()  # fmt: skip
    coarse = frequencies(blade, count=6)[0]
    fine = frequencies(blade, count=6, elements=4 * DEFAULT_ELEMENTS)[0]
    assert np.max(np.abs(coarse / fine - 1)) < 1e-4


def test_tracking_follows_crossing_modes():
    # EI_lag = 4 EI_flap: at rest lag₁ = 2 flap₁ lies between flap₁ and flap₂; at λ = 12
    # lag₁ (8.53) has fallen below flap₁ (13.17). Tracked by shape, each mode keeps its type.
    data = fan(build_model(uniform(12.0)), np.linspace(0, 12 * 30 / math.pi, 25), 4)
    for j in range(4):
        assert len({types[j] for types in data.types}) == 1
    assert data.types[0][:2] == ["flap", "lag"]
    assert data.omega[-1, 1] < data.omega[-1, 0]  # crossed
    final = natural_modes(build_model(uniform(12.0)), 12 * 30 / math.pi, 4).omega
    np.testing.assert_allclose(np.sort(data.omega[-1]), final, rtol=1e-12)


def test_divergence_is_reported():
    # EA below m Ω² R²: the axial mode's stiffness is negative.
    from rotorstab.errors import ConvergenceError

    with pytest.raises(ConvergenceError, match="diverges"):
        frequencies(uniform(12.0, ea=10.0))


@pytest.mark.parametrize(
    ("tables", "match"),
    [({"mass_offset": 0.1}, "needs stations.inertia_radius"),
     ({"mass_offset": 0.1, "inertia_radius": 0.05, "gj": 1.0}, "must be < inertia_radius"),
     ({"ei_flap": -1.0}, "must be > 0")],
)  # fmt: skip
def test_bad_sections_refused(tables, match):
    with pytest.raises(ConfigError, match=match):
        uniform(1.0, **tables)


def test_lock_number():
    # γ = ρ a c R⁴ / ∫ m r² dr: a uniform blade from 0.2 R, m = 3: I = (1 - 0.008) R³.
    stations = {"r": np.array([0.0, 0.5, 2.0]), "mass": np.full(3, 3.0),
                "ei_flap": np.ones(3), "ei_lag": np.ones(3)}  # fmt: skip
    blade = Blade("g", 2.0, 0.4, 300.0, "hinged", stations, chord=0.1, air_density=1.2,
                  lift_slope=6.0)  # fmt: skip
    inertia = 3.0 * (2.0**3 - 0.4**3) / 3
    assert blade.lock_number() == pytest.approx(1.2 * 6.0 * 0.1 * 2.0**4 / inertia, rel=1e-12)
    assert uniform().lock_number() is None


def test_fine_sparse_model_shift_sits_among_the_wanted_modes():
    # A 1,024-element model (8,202 unknowns, sparse): the shift-invert Lanczos solver
    # converges with the spread of 1/(ω² + s) over the wanted modes, and a shift that
    # grew with the mesh (1e-6 of the mean K_ii/M_ii: 1.7e9 rad²/s² here, against ω₁²
    # ≈ 1e3) made it take seconds a speed, minutes at 2,000 elements. The shift must
    # stay on the wanted modes' scale and the frequencies be those of a fine dense model.
    from rotorstab.blade.modes import _coarse_eigenvalues, _shift

    blade = load_blade(CONFIGS / "hingeless-blade.yaml")
    model = build_model(blade, 1024)
    assert __import__("scipy.sparse").sparse.issparse(model.mass)
    omega = blade.rpm * math.pi / 30.0
    fine = natural_modes(model, blade.rpm, 10)
    shift = _shift(model, model.stiffness(omega), omega, _coarse_eigenvalues(model, omega, 10))
    assert 2 * omega**2 < shift < fine.omega[-1] ** 2
    # 128 elements are within 5e-9 of 320 (docs/blade.md, convergence table).
    dense = natural_modes(build_model(blade, 128), blade.rpm, 10)
    np.testing.assert_allclose(fine.omega[:6], dense.omega[:6], rtol=2e-8)
    assert fine.types == dense.types


def test_sparse_path_agrees_with_dense(monkeypatch):
    # Beyond DENSE_LIMIT unknowns the matrices are sparse and ARPACK solves them: the same
    # modes (a fine station table must not need gigabytes of dense matrices).
    import rotorstab.blade.fe as fe

    blade = load_blade(CONFIGS / "hingeless-blade.yaml")
    dense = natural_modes(build_model(blade, 32), blade.rpm, 8)
    monkeypatch.setattr(fe, "DENSE_LIMIT", 0)
    model = build_model(blade, 32)
    assert __import__("scipy.sparse").sparse.issparse(model.mass)
    sparse = natural_modes(model, blade.rpm, 8)
    np.testing.assert_allclose(sparse.omega, dense.omega, rtol=1e-9)
    assert sparse.types == dense.types
    data = fan(model, np.array([0.0, 190.0, 380.0]), 4)
    np.testing.assert_allclose(np.sort(data.omega[-1]), dense.omega[:4], rtol=1e-9)


def _ritz_flap_torsion(lam: float, e: float, k: float, k1: float, gj: float) -> np.ndarray:
    """Lowest five ω of the unit blade's flap-torsion problem (β = 0) by Rayleigh-Ritz.

    An independent discretization of the same energies: global polynomial bases
    w = x² P_j(2x-1), φ = x P_j(2x-1) (Legendre P_j, j < 14), 40-point Gauss quadrature.
    """
    from numpy.polynomial import Legendre, Polynomial

    x, wq = np.polynomial.legendre.leggauss(40)
    x, wq = 0.5 * (x + 1), 0.5 * wq
    legendre = [Legendre.basis(j).convert(kind=Polynomial)(Polynomial([-1, 2])) for j in range(14)]
    w = np.array(
        [[f(x), f.deriv()(x), f.deriv(2)(x)] for f in (Polynomial([0, 0, 1]) * q for q in legendre)]
    )
    p = np.array([[f(x), f.deriv()(x)] for f in (Polynomial([0, 1]) * q for q in legendre)])

    def inner(a, b, weight):
        return np.einsum("g,ig,jg->ij", wq * weight, a, b)

    tension = lam**2 * (1 - x**2) / 2
    k_ww = inner(w[:, 2], w[:, 2], 1.0) + inner(w[:, 1], w[:, 1], tension)
    k_pp = inner(p[:, 1], p[:, 1], gj) + inner(p[:, 0], p[:, 0], lam**2 * (k**2 - 2 * k1**2))
    k_wp = inner(w[:, 1], p[:, 0], lam**2 * e * x)  # 2P' ∋ 2 Ω² m e x φ w' at β = 0
    m_wp = inner(w[:, 0], p[:, 0], e)
    stiffness = np.block([[k_ww, k_wp], [k_wp.T, k_pp]])
    mass = np.block([[inner(w[:, 0], w[:, 0], 1.0), m_wp], [m_wp.T, inner(p[:, 0], p[:, 0], k**2)]])
    return np.sqrt(__import__("scipy.linalg").linalg.eigh(stiffness, mass, eigvals_only=True)[:5])


@pytest.mark.parametrize(("lam", "e"), [(0.0, 0.05), (6.0, 0.05), (10.0, -0.08)])
def test_mass_offset_flap_torsion_against_ritz(lam, e):
    # Mass offset couples flap and torsion (inertia, and in rotation the Ω² m e x φ w'
    # term); lag is far away (EI_lag = 10⁴). FE and Ritz agree to 1e-6.
    blade = uniform(lam, ei_lag=1e4, gj=0.5, mass_offset=e, inertia_radius=0.1,
                    inertia_radius_flap=0.02)  # fmt: skip
    omega = frequencies(blade, rpm=lam * 30 / math.pi, count=5)[0]
    np.testing.assert_allclose(omega, _ritz_flap_torsion(lam, e, 0.1, 0.02, 0.5), rtol=1e-6)


def test_fan_reports_each_speed():
    blade = load_blade(CONFIGS / "hingeless-blade.yaml")
    model = build_model(blade, 16)
    seen = []
    rpms = np.array([0.0, 190.0, 380.0])
    data = fan(model, rpms, 4, progress=lambda done, total: seen.append((done, total)))
    assert seen == [(1, 3), (2, 3), (3, 3)]
    np.testing.assert_array_equal(data.omega, fan(model, rpms, 4).omega)


STIFF_HINGED = """
name: stiff-hinged
radius: 1.0
root: 0.05
rpm: 114.59
root_condition: hinged
stations:
  r: [0.0, 1.0]
  mass: [1.0, 1.0]
  ei_flap: [1.44e10, 1.44e10]
  ei_lag: [1.44e10, 1.44e10]
"""


def test_a_fine_mesh_lost_to_rounding_is_an_error_not_a_wrong_table(tmp_path):
    # EI = 10¹⁰ m Ω² R⁴ on a hinge at e = 0.05: the rigid flap mode has p² = 1 + 3e/(2(1 - e))
    # exactly. 64 elements (dense) keep it; at 1,000 (sparse) the solver's shapes are
    # rounding and p came out 1.232: now a ConvergenceError that says what to do.
    from rotorstab.errors import ConvergenceError

    path = tmp_path / "stiff-hinged.yaml"
    path.write_text(STIFF_HINGED)
    blade = load_blade(path)
    omega = blade.rpm * math.pi / 30.0
    exact = math.sqrt(1.0 + 3.0 * 0.05 / (2.0 * 0.95))
    modes = natural_modes(build_model(blade), blade.rpm, 4)
    assert modes.omega[modes.first("flap")] / omega == pytest.approx(exact, rel=1e-7)
    with pytest.raises(ConvergenceError, match="use fewer elements"):
        natural_modes(build_model(blade, 1000), blade.rpm, 4)
