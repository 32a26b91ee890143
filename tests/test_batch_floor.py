"""The faster pieces of the batched single-blade path against the ones they replace.

Each is checked against an independent computation: the Fourier-operator assembly of
the batch Floquet stage against the entry-by-entry direct formulation of
:mod:`rotorstab.floquet.cheb_solve`, the plane products of the stacked mode analysis
against numpy's matmul, and the batch's parameter constructor against the keyword one.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rotorstab.errors import ConfigError
from rotorstab.floquet import batch
from rotorstab.floquet.cheb_solve import direct_solve
from rotorstab.floquet.chebyshev import fourier_coefficients
from rotorstab.floquet.mode_samples import (
    KEY_BASE,
    _plane_product,
    sample_scale,
    sampled_transitions,
    sampling_keys,
)
from rotorstab.model import RotorParameters

TWO_PI = 2.0 * math.pi


def _series(rng, systems, harmonics, n=2):
    cos = rng.standard_normal((systems, harmonics, n, n)) * 0.3
    sin = rng.standard_normal((systems, harmonics, n, n)) * 0.3
    sin[:, 0] = 0.0
    return cos, sin


@pytest.mark.parametrize("harmonics", [4, 24])  # harmonic operators; Chebyshev operators
def test_batch_transition_matrices_match_the_entrywise_direct_formulation(harmonics):
    rng = np.random.default_rng(7)
    C, K = _series(rng, 3, harmonics), _series(rng, 3, harmonics)
    q, m, omega = 16, 4, 1.0
    phi, _, _, _ = batch._solve_at(q, m, C, K, omega, TWO_PI)
    h = TWO_PI / m
    starts = np.arange(m) * h
    dc, ds = batch._derivative(*C, omega)
    n = 2
    for p in range(3):
        # Unit mass: P = C, R = K − C', each entry expanded on its own.
        Pc = fourier_coefficients(C[0][p], C[1][p], omega, starts, h, 2 * q - 1)
        Rc = fourier_coefficients(K[0][p] - dc[p], K[1][p] - ds[p], omega, starts, h, 2 * q - 1)
        Mc = np.zeros_like(Pc)
        Mc[..., 0] = np.eye(n)
        eye, zero = np.broadcast_to(np.eye(n), (m, n, n)), np.zeros((m, n, n))
        damp = batch._values(C[0][p : p + 1], C[1][p : p + 1], omega, np.arange(m + 1) * h)[0]
        phis, _ = direct_solve(Mc, Pc, Rc, (eye, zero, damp[:-1]), (eye, zero, damp[1:]), h, q)
        ref = phis[0]
        for j in range(1, m):
            ref = phis[j] @ ref
        assert np.allclose(phi[p], ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


def test_batch_rows_of_a_system_do_not_depend_on_the_stack():
    rng = np.random.default_rng(3)
    C, K = _series(rng, 9, 4), _series(rng, 9, 4)
    whole = batch._solve_at(16, 4, C, K, 1.0, TWO_PI)
    alone = batch._solve_at(16, 4, (C[0][4:5], C[1][4:5]), (K[0][4:5], K[1][4:5]), 1.0, TWO_PI)
    for a, b in zip(whole[:3], alone[:3], strict=True):
        assert np.array_equal(a[4:5], b)
    for samples in (16, 32):
        got = whole[3].displacement_samples(np.array([4]), samples)
        assert np.array_equal(got, alone[3].displacement_samples(np.array([0]), samples))


def test_mode_samples_of_the_chebyshev_solution_are_the_transition_matrix():
    # Independent value: Φ(t_k) by DOP853 at rtol 1e-12 (its displacement rows).
    from scipy.integrate import solve_ivp

    rng = np.random.default_rng(5)
    C, K = _series(rng, 2, 4), _series(rng, 2, 4)
    for series in (*C, *K):
        series[0, 1:] *= 0.1  # system 0: 16 samples; system 1: more
    C[0][:, 0] += np.eye(2) * 0.2
    K[0][:, 0] += np.diag([1.3, 0.6])
    result = batch.direct_fourier_batch(C, K, TWO_PI, 1e-9, mode_samples=True)
    n, N = 2, 4
    # The sample counts are those of the Runge–Kutta sampling of the same systems.
    scale = sample_scale(C, K, np.abs(np.linalg.eigvals(_mean(C, K))).max(axis=1))
    counts = sampling_keys(TWO_PI, None, scale) // KEY_BASE
    assert sorted(result.samples) == sorted(set(counts.tolist())) and len(result.samples) == 2
    for samples, (systems, phis) in result.samples.items():
        t = np.arange(samples) * (TWO_PI / samples)
        for p, got in zip(systems.tolist(), phis, strict=True):
            assert counts[p] == samples

            def rhs(time, x, p=p):
                trig = np.cos(np.arange(4) * time), np.sin(np.arange(4) * time)
                c = np.einsum("h,hij->ij", trig[0], C[0][p]) + np.einsum(
                    "h,hij->ij", trig[1], C[1][p]
                )
                k = np.einsum("h,hij->ij", trig[0], K[0][p]) + np.einsum(
                    "h,hij->ij", trig[1], K[1][p]
                )
                X = x.reshape(N, N)
                return np.concatenate([X[n:], -k @ X[:n] - c @ X[n:]]).ravel()

            sol = solve_ivp(rhs, (0.0, TWO_PI), np.eye(N).ravel(), method="DOP853",
                            t_eval=t, rtol=1e-12, atol=1e-13)  # fmt: skip
            ref = sol.y.T.reshape(samples, N, N)
            assert np.allclose(got, ref[:, :n], rtol=0, atol=1e-8 * np.abs(ref).max())


def _mean(C, K):
    P = C[0].shape[0]
    mean = np.zeros((P, 4, 4))
    mean[:, :2, 2:] = np.eye(2)
    mean[:, 2:, :2] = -K[0][:, 0]
    mean[:, 2:, 2:] = -C[0][:, 0]
    return mean


def test_plane_products_are_matrix_products():
    rng = np.random.default_rng(1)
    x, y = rng.standard_normal((2, 4, 3, 5)), rng.standard_normal((4, 4, 3, 5))
    got = _plane_product(x, y)
    ref = np.einsum("ijtp,jktp->iktp", x, y)
    assert np.allclose(got, ref, rtol=1e-14, atol=1e-14)


def test_sampled_transitions_by_planes_match_the_stacked_matmul():
    rng = np.random.default_rng(2)
    P, n = 6, 2
    L = rng.standard_normal((P, n, 2 * n))

    def state(times):
        a = np.zeros((P, len(times), 2 * n, 2 * n))
        a[:, :, :n, n:] = np.eye(n)
        a[:, :, n:, :] = L[:, None] * (1.0 + 0.3 * np.cos(times))[None, :, None, None]
        return a

    def planes(times):
        return np.ascontiguousarray(state(times).transpose(2, 3, 1, 0))

    scale = np.full(P, 3.0)
    ref = sampled_transitions(state, TWO_PI, 16, scale)
    got = sampled_transitions(planes, TWO_PI, 16, scale, planes=True, companion=n)
    assert np.allclose(got, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


def test_parameters_from_a_mapping_are_those_of_the_keyword_constructor():
    point = {**RotorParameters(p=1.3, omega_zeta=0.8, precone=0.02).as_dict(), "index": 5}
    keys = {k: v for k, v in point.items() if k != "index"}
    assert RotorParameters.from_mapping(point) == RotorParameters(**keys)
    assert RotorParameters.from_mapping({"trim": "fixed", "theta0": 0.1}) == RotorParameters(
        trim="fixed", theta0=0.1
    )
    for bad in ({"p": "1.2"}, {"blades": 2.0}, {"mu": True}, {"elastic_coupling": 0.5, "p": 1.0}):
        with pytest.raises(ConfigError) as want:
            RotorParameters(**bad)
        with pytest.raises(ConfigError) as got:
            RotorParameters.from_mapping(bad)
        assert str(got.value) == str(want.value)


@pytest.mark.parametrize("samples", [None, 32])
def test_sampling_keys_are_those_of_the_scalar_functions(samples):
    from rotorstab.floquet import mode_samples as modes

    rng = np.random.default_rng(5)
    # Random scales and scales at (and one ulp above) the powers of two of both rules.
    edges = 2.0 ** np.arange(0, 8) * TWO_PI / 4.0
    scale = np.concatenate([rng.uniform(1.0, 100.0, 2000), edges, np.nextafter(edges, 1e9)])
    got = modes.sampling_keys(TWO_PI, samples, scale)
    counts = [samples or modes.sample_count(TWO_PI, float(x)) for x in scale]
    pairs = zip(counts, scale, strict=True)
    want = [k * modes.KEY_BASE + modes._substeps(TWO_PI, k, float(x)) for k, x in pairs]
    assert got.tolist() == want


def test_bessel_terms_of_many_arguments_are_the_scalar_ones():
    from rotorstab.floquet.chebyshev import bessel_terms, bessel_terms_many

    rng = np.random.default_rng(11)
    # Ordinary arguments, decades apart, and the 3-digit rounding's ties and decades.
    z = np.concatenate(
        [
            rng.uniform(0.0, 10.0, 3000),
            10.0 ** rng.uniform(-8.0, 8.0, 3000),
            [0.0, 1.0, 10.0, 9.995, 9.9951, 1.005, 1.0049999999, 123.5, 1e-30, 1e30],
        ]
    )
    for eps in (1e-6, 3e-9, 1e-13):
        assert bessel_terms_many(z, eps) == [bessel_terms(x, eps) for x in z]


def test_batch_modes_from_chebyshev_samples_agree_with_the_runge_kutta_sampling():
    # A different sampling of the same systems (RK4 to a few digits): the same resolved
    # frequencies and names' energies to those digits.
    from rotorstab.floquet.modes import batch_modes, fourier_modes

    rng = np.random.default_rng(11)
    C, K = _series(rng, 6, 4), _series(rng, 6, 4)
    for series in (*C, *K):
        series[:, 1:] *= 0.3
    C[0][:, 0] += np.eye(2) * 0.1
    K[0][:, 0] += np.diag([1.2, 0.5])
    result = batch.direct_fourier_batch(C, K, TWO_PI, 1e-9, mode_samples=True)
    systems = np.flatnonzero(result.ok)
    assert systems.size == 6
    got = batch_modes(C, K, TWO_PI, result, systems)
    ref = fourier_modes(C, K, TWO_PI, result.exponents, result.vectors)
    assert np.array_equal(got.harmonic, ref.harmonic)
    assert np.allclose(got.frequency, ref.frequency, rtol=0, atol=1e-12)
    assert np.allclose(got.energy, ref.energy, rtol=0, atol=1e-4)
    assert np.array_equal(got.shape, ref.shape)  # from the eigenvectors alone


def test_a_system_does_not_depend_on_the_harmonics_of_its_stack_mates():
    # Stacked with a system of 12 harmonics, a system of 5 is padded with zeros to 12:
    # its sums over harmonics must still be its own (the same numbers as alone).
    rng = np.random.default_rng(9)
    C, K = _series(rng, 2, 12), _series(rng, 2, 12)
    for series in (*C, *K):
        series[0, 5:] = 0.0
        series[:, 1:] *= 0.2
    C[0][:, 0] += np.eye(2) * 0.2
    K[0][:, 0] += np.diag([1.3, 0.6])
    whole = batch.direct_fourier_batch(C, K, TWO_PI, 1e-9, mode_samples=True)
    alone = batch.direct_fourier_batch(
        (C[0][:1, :5], C[1][:1, :5]), (K[0][:1, :5], K[1][:1, :5]), TWO_PI, 1e-9,
        mode_samples=True,
    )  # fmt: skip
    assert whole.ok.all() and alone.ok.all()
    for name in ("ftm", "exponents", "error_estimate", "liouville", "terms", "vectors"):
        assert np.array_equal(getattr(whole, name)[:1], getattr(alone, name))
    from rotorstab.floquet.modes import fourier_modes

    both = fourier_modes(C, K, TWO_PI, whole.exponents, whole.vectors)
    one = fourier_modes((C[0][:1, :5], C[1][:1, :5]), (K[0][:1, :5], K[1][:1, :5]), TWO_PI,
                        alone.exponents, alone.vectors)  # fmt: skip
    for name in ("frequency", "damping_ratio", "energy", "shape"):
        assert np.array_equal(getattr(both, name)[:1], getattr(one, name))
