"""Trim and blade perturbation matrices of many operating points at once.

The same formulas as :mod:`rotorstab.model.trim` and
:mod:`rotorstab.model.perturbation`, evaluated with numpy broadcasting over a stack of
P points that share a hinge sequence. Every point follows its own Newton iteration
(converged points are frozen, the others go on), so a point's result does not depend
on which other points share its batch. Points the batch path cannot settle (no trim
convergence, a Jacobian series that fails its check) are reported, not guessed: the
caller computes them one by one with the scalar functions, which raise the errors
that name them.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Sequence
from dataclasses import dataclass, fields
from types import SimpleNamespace

import numpy as np
from numpy.typing import NDArray

from rotorstab.model.aerodynamics import pitch, residual
from rotorstab.model.options import coupled_pitch, inertia_terms, spring_moments
from rotorstab.model.parameters import LIFT_SLOPE, RotorParameters
from rotorstab.model.perturbation import NOISE_RTOL
from rotorstab.model.trim import ELASTIC_SAMPLES as ELASTIC_TRIM_SAMPLES
from rotorstab.model.trim import MAX_ELASTIC_SAMPLES, inflow_ratio, linear_trim, trim_residual

__all__ = ["BladeSeriesBatch", "ParameterStack", "TrimBatch", "blade_series_batch", "trim_batch"]

_NUMERIC = ("p", "omega_zeta", "mu", "gamma", "ct_sigma", "sigma", "cd0", "zeta_beta", "zeta_zeta")
#: The options the batch path carries (moment trim only: a periodic orbit is scalar).
_OPTIONS = ("precone", "kp_beta", "kp_zeta", "elastic_coupling")
_KEYS = _NUMERIC + _OPTIONS
_STACKED = operator.attrgetter(*_KEYS)
_STEP = 1e-30
_PROBE = 1j * _STEP * np.eye(5)
# Complex-step directions β, ζ, β', ζ', β'', ζ'' (as in perturbation.py).
_DIRECTIONS = 1j * _STEP * np.eye(6)[:, :, None]
#: The blade matrices are trigonometric polynomials of degree 3 (the pitch, μ cos ψ and
#: μ sin ψ terms meet at most three times in θ U_T²); 8 uniform samples resolve
#: harmonics 0…3 exactly, and each series is checked at incommensurate azimuths.
BLADE_SAMPLES = 8
_PSI = 2.0 * np.pi * np.arange(BLADE_SAMPLES) / BLADE_SAMPLES
#: With elastic coupling the springs hold sin θ, cos θ: the series is no longer a
#: polynomial, its harmonics decay geometrically; 32 samples (harmonics 0…15) hold it
#: to rounding for |θ| ≤ 0.8 rad, and the check below catches any point they do not.
ELASTIC_SAMPLES = 32
_PSI_E = 2.0 * np.pi * np.arange(ELASTIC_SAMPLES) / ELASTIC_SAMPLES
#: Finest rule the batch tries for a series before leaving the point to the scalar path.
MAX_ELASTIC_SERIES_SAMPLES = 256
_CHECK_PSI = 2.0 * np.pi * np.array([0.1234567, 0.5772157, 0.8660254])


@dataclass(frozen=True)
class ParameterStack:
    """P moment-trim operating points with one hinge sequence and inertia, as arrays.

    Attributes
    ----------
    hinge : str
        Hinge sequence shared by all points.
    values : dict of str to ndarray, shape (P,)
        p, omega_zeta, mu, gamma, ct_sigma, sigma, cd0, zeta_beta, zeta_zeta, and the
        options precone, kp_beta, kp_zeta, elastic_coupling.
    inertia : str
        Inertia model shared by all points.
    """

    hinge: str
    values: dict[str, NDArray[np.float64]]
    inertia: str = "second-degree"

    @classmethod
    def from_parameters(cls, points: Sequence[RotorParameters]) -> ParameterStack:
        """Stack validated parameter objects (one hinge and inertia, moment trim)."""
        hinges = {pt.hinge for pt in points}
        if len(hinges) != 1:
            raise ValueError(f"a stack needs one hinge sequence, got {sorted(hinges)}")
        inertias = {pt.inertia for pt in points}
        if len(inertias) != 1 or any(pt.trim != "moment" for pt in points):
            raise ValueError("a stack needs one inertia model and the moment trim")
        # One attribute getter per point, one conversion of all (validated values are
        # floats: the same numbers as float() of each).
        table = np.array([_STACKED(pt) for pt in points], dtype=float).reshape(-1, len(_KEYS))
        values = {k: np.ascontiguousarray(table[:, j]) for j, k in enumerate(_KEYS)}
        return cls(hinges.pop(), values, inertias.pop())

    @property
    def size(self) -> int:
        """P, the number of points."""
        return self.values["p"].size

    def take(self, index: NDArray[np.intp]) -> ParameterStack:
        """The sub-stack of the points ``index``."""
        return ParameterStack(
            self.hinge, {k: v[index] for k, v in self.values.items()}, self.inertia
        )

    def shaped(self, ndim: int) -> SimpleNamespace:
        """A duck-typed parameter object whose arrays have shape (P, 1, …, 1).

        ``ndim`` is the total number of axes, so that the arrays broadcast against
        the trailing (probe, ψ …) axes of the model's formulas.
        """
        shape = (self.size,) + (1,) * (ndim - 1)
        attrs = {k: v.reshape(shape) for k, v in self.values.items()}
        attrs["drag_ratio"] = attrs["cd0"] / LIFT_SLOPE
        attrs["thrust_coefficient"] = attrs["sigma"] * attrs["ct_sigma"]
        return SimpleNamespace(hinge=self.hinge, inertia=self.inertia, **attrs)


@dataclass(frozen=True)
class TrimBatch:
    """Trim of P points.

    Attributes
    ----------
    unknowns : ndarray, shape (P, 5)
        (θ₀, θ₁c, θ₁s, β₀, ζ₀) in rad.
    inflow : ndarray, shape (P,)
        λ.
    residual : ndarray, shape (P,)
        Max abs of the five trim equations.
    iterations : ndarray of int, shape (P,)
    converged : ndarray of bool, shape (P,)
        False where the residual did not reach the tolerance.
    """

    unknowns: NDArray[np.float64]
    inflow: NDArray[np.float64]
    residual: NDArray[np.float64]
    iterations: NDArray[np.int64]
    converged: NDArray[np.bool_]


def trim_batch(stack: ParameterStack, *, tol: float = 1e-12, max_iter: int = 30) -> TrimBatch:
    """Moment trim of every point of ``stack`` (the algorithm of :func:`~.trim.trim`).

    Newton with a complex-step Jacobian from the linear first guess, with the same
    step-halving safeguard; each point stops as soon as its residual is below ``tol``.
    With elastic coupling, as the scalar trim, the averages are confirmed on a 4×
    finer rule, and the points it does not confirm are solved again on that rule (in
    the batch, up to :data:`~.trim.MAX_ELASTIC_SAMPLES`; beyond, they are left
    unconverged for the scalar path, which names them).
    """
    inflow = np.asarray(inflow_ratio(stack.shaped(1)))
    out = _newton_batch(stack, inflow, tol, max_iter, None)
    if not np.any(stack.values["elastic_coupling"] != 0.0):
        return out
    x, residual, iterations, converged = out.unknowns, out.residual, out.iterations, out.converged
    samples = ELASTIC_TRIM_SAMPLES
    pending = np.flatnonzero(converged)
    while pending.size:
        finer = trim_residual(x[pending, None, :], stack.take(pending).shaped(3),
                              inflow[pending, None, None], 4 * samples)[:, 0, :]  # fmt: skip
        check = np.max(np.abs(finer), axis=1)
        residual[pending] = np.maximum(residual[pending], check)
        pending = pending[~(check < tol)]
        samples *= 4
        if samples > MAX_ELASTIC_SAMPLES:
            converged[pending] = False
            break
        again = _newton_batch(stack.take(pending), inflow[pending], tol, max_iter, samples)
        x[pending], residual[pending] = again.unknowns, again.residual
        iterations[pending], converged[pending] = again.iterations, again.converged
        pending = pending[again.converged]
    return TrimBatch(x, inflow, residual, iterations, converged)


def _newton_batch(
    stack: ParameterStack, inflow: NDArray, tol: float, max_iter: int, samples: int | None
) -> TrimBatch:
    """The Newton iteration of :func:`trim_batch` on the ``samples``-azimuth rule."""
    size = stack.size
    x = linear_trim(stack.shaped(1), inflow)
    x_prev = x.copy()
    norm = np.full(size, np.inf)
    residual_out = np.full(size, np.nan)
    iterations = np.zeros(size, dtype=np.int64)
    converged = np.zeros(size, dtype=bool)
    active = np.ones(size, dtype=bool)
    for iteration in range(max_iter + 1):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        res = np.empty((idx.size, 5))
        jac_rows = np.ones(idx.size, dtype=bool)
        # Near the root (the last residual below √tol: Newton's next is below tol, as a
        # rule) the residual alone usually settles the point: only the first of the
        # five complex steps is evaluated (its real part is the residual, to the bit
        # that of the scalar trim), and the whole Jacobian for the points it does not.
        near = np.flatnonzero(norm[idx] < math.sqrt(tol))
        if near.size:
            rows = idx[near]
            value = trim_residual(x[rows, None, :] + _PROBE[:1], stack.take(rows).shaped(3),
                                  inflow[rows, None, None], samples)[:, 0, :].real  # fmt: skip
            res[near] = value
            jac_rows[near] = ~(np.max(np.abs(value), axis=1) < tol)
        probe = np.flatnonzero(jac_rows)
        f = np.empty((idx.size, 5, 5), dtype=complex)
        if probe.size:
            rows = idx[probe]
            f[probe] = trim_residual(x[rows, None, :] + _PROBE, stack.take(rows).shaped(3),
                                     inflow[rows, None, None], samples)  # fmt: skip
            res[probe] = f[probe, 0, :].real
        new_norm = np.max(np.abs(res), axis=1)
        bad = ~np.isfinite(new_norm)
        done = ~bad & (new_norm < tol)
        converged[idx[done]] = True
        residual_out[idx[done]] = new_norm[done]
        iterations[idx[done]] = iteration
        active[idx[bad | done]] = False
        overshoot = ~bad & ~done & (new_norm > norm[idx])
        back = idx[overshoot]
        x[back] = x_prev[back] + 0.5 * (x[back] - x_prev[back])
        step_rows = ~bad & ~done & ~overshoot
        if not np.any(step_rows):
            continue
        rows = idx[step_rows]
        norm[rows] = new_norm[step_rows]
        jac = f[step_rows].imag.transpose(0, 2, 1) / _STEP
        step, ok = _solve_each(jac, -res[step_rows])
        active[rows[~ok]] = False
        x_prev[rows] = x[rows]
        x[rows[ok]] = x[rows[ok]] + step[ok]
    return TrimBatch(x, inflow, residual_out, iterations, converged)


def _solve_each(
    jac: NDArray[np.float64], rhs: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Batched solve; a singular matrix fails only its own row."""
    try:
        return np.linalg.solve(jac, rhs[..., None])[..., 0], np.ones(len(rhs), dtype=bool)
    except np.linalg.LinAlgError:
        out = np.zeros_like(rhs)
        ok = np.ones(len(rhs), dtype=bool)
        for i in range(len(rhs)):
            try:
                out[i] = np.linalg.solve(jac[i], rhs[i])
            except np.linalg.LinAlgError:
                ok[i] = False
        return out, ok


@dataclass(frozen=True)
class BladeSeriesBatch:
    """Fourier coefficients of the blade damping and stiffness of P points.

    Attributes
    ----------
    damping_cos, damping_sin, stiffness_cos, stiffness_sin : ndarray, shape (P, H + 1, 2, 2)
        Harmonics 0…H of C(ψ) and K(ψ), period 2π (as :class:`FourierSeries`); H = 3,
        or up to 127 with elastic coupling (rounding-level harmonics dropped). With
        exact inertia the (constant) mass matrix M of the constant trim is divided
        out: these are M⁻¹C and M⁻¹K, a unit-mass system with the same transition
        matrix.
    valid : ndarray of bool, shape (P,)
        The series reproduce direct Jacobians at check azimuths (to 1e-12 relative).
    """

    damping_cos: NDArray[np.float64]
    damping_sin: NDArray[np.float64]
    stiffness_cos: NDArray[np.float64]
    stiffness_sin: NDArray[np.float64]
    valid: NDArray[np.bool_]


def _jacobians(
    stack: ParameterStack, trim: TrimBatch, psi: NDArray[np.float64]
) -> NDArray[np.float64]:
    """∂R/∂(β, ζ, β', ζ', β'', ζ'') at azimuths ψ, shape (P, N, 2, 6)."""
    params = stack.shaped(3)
    x = trim.unknowns
    th0, th1c, th1s, b0, z0 = (x[:, j, None, None] for j in range(5))
    d = _DIRECTIONS[:, :4]  # the directions β, ζ, β', ζ' through the whole residual
    theta = pitch(psi, th0, th1c, th1s)
    r_beta, r_zeta = residual(
        params, (b0 + d[0], z0 + d[1]), (d[2], d[3]), (d[4], d[5]), psi, theta,
        trim.inflow[:, None, None],
    )  # fmt: skip
    # Laid out (P, 2, 6, N) in memory as before (the series' FFT over ψ gives other
    # rounding on another layout).
    out = np.empty((stack.size, 2, 6, psi.size)).transpose(0, 3, 1, 2)
    out[..., :4] = np.stack([r_beta.imag, r_zeta.imag], axis=1).transpose(0, 3, 1, 2) / _STEP
    # β'', ζ'' enter only the inertia terms (the moments, springs and damping hold
    # q, q'): ∂R/∂q'' is the imaginary part of I alone, to the bit that of the whole
    # residual — the identity for second-degree inertia.
    if stack.inertia == "second-degree":
        out[..., 4:] = np.eye(2)
    else:
        d = _DIRECTIONS[:, 4:]
        i_beta, i_zeta = inertia_terms(params, (b0 + d[0], z0 + d[1]), (d[2], d[3]), (d[4], d[5]))
        mass = np.stack([i_beta.imag, i_zeta.imag], axis=1).transpose(0, 3, 1, 2) / _STEP
        out[..., 4:] = mass  # constant in ψ (a constant trim): broadcast over N
    return out


def _elastic_jacobians(
    stack: ParameterStack, trim: TrimBatch, psi: NDArray[np.float64]
) -> NDArray[np.float64]:
    """:func:`_jacobians` at N uniform azimuths (N a multiple of 8) with elastic coupling.

    Only the springs need the N azimuths: the rest of the residual (inertia, damping,
    aerodynamics; evaluated with R = 0, whose springs are linear) has Jacobians that
    are trigonometric polynomials of degree 3, which 8 of the N azimuths give exactly
    at all N by their Fourier series. The springs' Jacobian (columns β, ζ only: the
    springs do not depend on the rates) is evaluated at all N, with the R = 0 springs'
    constant Jacobian taken out.
    """
    samples = psi.size
    rigid = ParameterStack(
        stack.hinge,
        {**stack.values, "elastic_coupling": np.zeros(stack.size)},
        stack.inertia,
    )
    coarse = _jacobians(rigid, trim, _PSI)  # (P, 8, 2, 6)
    spec = np.fft.rfft(coarse, axis=1)
    spec[:, BLADE_SAMPLES // 2] = 0.0  # degree 3: nothing at the Nyquist harmonic
    padded = np.zeros((stack.size, samples // 2 + 1, 2, 6), dtype=complex)
    padded[:, : BLADE_SAMPLES // 2 + 1] = spec * (samples / BLADE_SAMPLES)
    jac = np.fft.irfft(padded, n=samples, axis=1)
    params = stack.shaped(3)
    x = trim.unknowns
    th0, th1c, th1s, b0, z0 = (x[:, j, None, None] for j in range(5))
    d = _DIRECTIONS
    beta, zeta = b0 + d[0, :2], z0 + d[1, :2]
    theta = coupled_pitch(params, pitch(psi, th0, th1c, th1s), beta, zeta)
    s_beta, s_zeta = spring_moments(params, beta, zeta, theta)  # (P, 2, N)
    springs = np.stack([s_beta.imag, s_zeta.imag], axis=1).transpose(0, 3, 1, 2) / _STEP
    linear = np.zeros((stack.size, 1, 2, 2))
    linear[:, 0, 0, 0] = stack.values["p"] ** 2 - 1.0
    linear[:, 0, 1, 1] = stack.values["omega_zeta"] ** 2
    jac[..., :2] += springs - linear
    return jac


def blade_series_batch(stack: ParameterStack, trim: TrimBatch) -> BladeSeriesBatch:
    """Exact Fourier series of C(ψ), K(ψ) for every point of ``stack`` about its trim."""
    elastic = bool(np.any(stack.values["elastic_coupling"] != 0.0))
    if not elastic:
        cos, sin, valid, _ = _sampled_series(stack, trim, _PSI)
    else:
        cos, sin, valid, scale = _elastic_series(stack, trim)
        # Harmonics at rounding level would make the Chebyshev expansion resolve
        # cos 15ψ for nothing: drop them (as exact_series does) and the trailing
        # harmonics no point of the stack has.
        noise = NOISE_RTOL * scale[:, None, None, None]
        cos[np.abs(cos) <= noise] = 0.0
        sin[np.abs(sin) <= noise] = 0.0
        present = np.flatnonzero(np.any((cos != 0.0) | (sin != 0.0), axis=(0, 2, 3)))
        top = int(present[-1]) + 1 if present.size else 1
        cos, sin = cos[:, :top], sin[:, :top]
    return BladeSeriesBatch(
        damping_cos=cos[..., 2:4],
        damping_sin=sin[..., 2:4],
        stiffness_cos=cos[..., 0:2],
        stiffness_sin=sin[..., 0:2],
        valid=valid,
    )


def _elastic_series(
    stack: ParameterStack, trim: TrimBatch
) -> tuple[NDArray, NDArray, NDArray[np.bool_], NDArray]:
    """The series of :func:`_sampled_series` on 32 azimuths, refined where needed.

    Points whose check the 32-point rule fails (slowly decaying harmonics near p = 1,
    where Δ(θ) has a pole close to the real axis) are sampled again on 64, 128, 256
    azimuths, in the batch; the harmonics are padded to a common length. Points no
    rule settles stay invalid (the scalar path then names them).
    """
    samples = ELASTIC_SAMPLES
    cos, sin, valid, scale = _sampled_series(stack, trim, _PSI_E)
    retry = np.flatnonzero(~valid)
    while retry.size and samples < MAX_ELASTIC_SERIES_SAMPLES:
        samples *= 2
        psi = 2.0 * np.pi * np.arange(samples) / samples
        sub = TrimBatch(*(getattr(trim, f.name)[retry] for f in fields(TrimBatch)))
        c, s, ok, sc = _sampled_series(stack.take(retry), sub, psi)
        width = c.shape[1]
        if width > cos.shape[1]:
            pad = ((0, 0), (0, width - cos.shape[1]), (0, 0), (0, 0))
            cos, sin = np.pad(cos, pad), np.pad(sin, pad)
        cos[retry], sin[retry] = 0.0, 0.0
        cos[retry, :width], sin[retry, :width] = c, s
        valid[retry], scale[retry] = ok, sc
        retry = retry[~ok]
    return cos, sin, valid, scale


def _sampled_series(
    stack: ParameterStack, trim: TrimBatch, psi: NDArray[np.float64]
) -> tuple[NDArray, NDArray, NDArray[np.bool_], NDArray]:
    """Harmonics 0…N/2 − 1 of (K, C) from N uniform samples, checked.

    Returns cos, sin of shape (P, N/2, 2, 4) (columns Δβ, Δζ, Δβ', Δζ'), whether the
    series reproduce direct Jacobians at incommensurate azimuths (to 1e-12
    relative), and the scale of each point's samples.
    """
    samples = psi.size
    if samples == BLADE_SAMPLES:
        jac = _jacobians(stack, trim, psi)  # (P, N, 2, 6)
    else:
        jac = _elastic_jacobians(stack, trim, psi)
    if stack.inertia != "second-degree":
        # About a constant trim M = ∂R/∂q'' is constant: M⁻¹(C, K) is the same system
        # with unit mass (a singular M makes the point non-finite: the scalar path).
        minv = np.linalg.inv(jac[:, :1, :, 4:6])
        jac = minv @ jac
    harmonics = samples // 2
    spec = np.fft.rfft(jac, axis=1) / samples
    cos = 2.0 * spec.real[:, :harmonics]
    sin = -2.0 * spec.imag[:, :harmonics]
    cos[:, 0] = spec.real[:, 0]
    sin[:, 0] = 0.0
    # Verify: the series must reproduce the Jacobian at incommensurate azimuths.
    k = np.arange(harmonics)
    phase = np.multiply.outer(_CHECK_PSI, k)
    series = np.einsum("nk,pkij->pnij", np.cos(phase), cos) + np.einsum(
        "nk,pkij->pnij", np.sin(phase), sin
    )
    direct = _jacobians(stack, trim, _CHECK_PSI)
    if stack.inertia != "second-degree":
        direct = minv @ direct
    scale = np.maximum(np.abs(jac).max(axis=(1, 2, 3)), 1.0)
    error = np.abs(series - direct).max(axis=(1, 2, 3))
    valid = np.isfinite(error) & (error <= 1e-12 * scale)
    return cos[..., :4], sin[..., :4], valid, scale
