"""Every Floquet method on the rotor systems, error measured in units of tol.

The reference is DOP853 at rtol = atol = 1e-13 on the same system, cross-checked
against the Chebyshev direct method at tol 1e-13 (two independent discretizations);
in hover the system is constant and the reference is expm(2πA) exactly (docs/model.md).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from rotorstab import METHODS, floquet
from rotorstab.model import RotorParameters, build_system, trim

ROTORS = {
    "b1-mu0.4-flap-lag": RotorParameters(blades=1, mu=0.4),
    "b1-mu0.3-lag-flap": RotorParameters(blades=1, mu=0.3, hinge="lag-flap", p=1.1, omega_zeta=0.7),
    "b3-mu0.3-mbc": RotorParameters(blades=3, mu=0.3, p=1.15, omega_zeta=1.4),
    "b4-mu0.2-mbc": RotorParameters(blades=4, mu=0.2),
}


@pytest.fixture(scope="module", params=list(ROTORS), ids=list(ROTORS))
def rotor(request):
    params = ROTORS[request.param]
    system = build_system(params, trim(params), full_mbc=True)
    ref = floquet(system, "dop853", tol=1e-11, rtol=1e-13, atol=1e-13)
    cheb = floquet(system, "cheb-direct", tol=1e-13)
    assert abs(ref.max_real_exponent - cheb.max_real_exponent) < 1e-11  # the reference holds
    return system, ref


# averaged approximates the system and meets no tol (tests/test_averaged.py).
@pytest.mark.parametrize("method", [m for m in METHODS if m != "averaged"])
def test_every_method_meets_tol_on_rotors(rotor, method):
    system, ref = rotor
    tol = 1e-7
    result = floquet(system, method, tol=tol)
    error = abs(result.max_real_exponent - ref.max_real_exponent)
    assert error <= tol, f"{method}: error {error / tol:.2f} tol"
    # All exponents, matched as sorted real parts: the distinct ones repeat b times.
    spread = np.max(np.abs(np.sort(result.exponents.real) - np.sort(ref.exponents.real)))
    assert spread <= 10 * tol
    # log det Φ = T Σ Re s_i, so exponent errors of tol allow N T tol in Liouville's identity.
    assert result.liouville <= max(1e-8, system.state_dim * system.period * tol)


def test_hover_rotor_is_expm_exactly():
    params = RotorParameters(blades=3, mu=0.0)
    system = build_system(params, trim(params), full_mbc=True)
    assert system.is_constant
    A = system.state_matrix(0.0)
    result = floquet(system, "cheb", tol=1e-10)
    np.testing.assert_allclose(result.ftm, expm(2 * math.pi * A), rtol=0, atol=1e-12)


@pytest.mark.parametrize("terms", [8, 11, 14, 17, 20])
def test_fixed_terms_error_estimate_bounds_the_actual_error(rotor, terms):
    # The tail estimate credits the observed coefficient decay (floquet.cheb_control);
    # it must still bound the actual error of every exponent's real part, measured
    # against the DOP853 reference.
    system, ref = rotor
    res = floquet(system, "cheb-direct", tol=1e-6, terms=terms, subintervals=1)
    actual = np.max(np.abs(np.sort(res.exponents.real) - np.sort(ref.exponents.real)))
    assert actual <= res.error_estimate + 1e-12
