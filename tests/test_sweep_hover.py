"""Kaza & Kvaternik (1979), Fig. 4 and conclusions 1-2, by a real sweep.

Hover, p = 1, C_T/σ = 0.2, zero structural damping: the lag-flap sequence is stable
for every ω_ζ; the flap-lag sequence has an unstable band that starts just above
ω_ζ = 1. (This model puts the band at about 1.012 < ω_ζ < 1.309.)
"""

from __future__ import annotations

import numpy as np

from rotorstab.sweep.case import parse_case
from rotorstab.sweep.runner import run_sweep

OMEGA = [round(float(w), 2) for w in np.arange(0.5, 1.6001, 0.01)]

CASE = f"""
name: kaza-kvaternik-hover
parameters:
  p: 1.0
  ct_sigma: 0.2
  mu: 0.0
  zeta_beta: 0.0
  zeta_zeta: 0.0
  omega_zeta: {OMEGA}
  hinge: [flap-lag, lag-flap]
solver:
  method: cheb
  tol: 1.0e-9
"""


def test_hover_flap_lag_band_and_lag_flap_stability(tmp_path):
    result = run_sweep(parse_case(CASE), tmp_path, workers=1)
    assert result.counts["failed"] == result.counts["suspect"] == 0
    assert result.panels == ["hinge"] and result.plane_axes is None
    by_hinge = {"flap-lag": [], "lag-flap": []}
    for row in result.points:
        by_hinge[row["hinge"]].append(row)

    lag_flap = by_hinge["lag-flap"]
    assert len(lag_flap) == len(OMEGA)
    assert all(r["status"] == "ok" and r["max_real_exponent"] < 0 for r in lag_flap)

    flap_lag = by_hinge["flap-lag"]
    unstable = [i for i, r in enumerate(flap_lag) if r["status"] == "unstable"]
    assert unstable, "flap-lag must have an unstable band in hover"
    assert unstable == list(range(unstable[0], unstable[-1] + 1))  # one band
    low, high = OMEGA[unstable[0]], OMEGA[unstable[-1]]
    assert 1.0 < low <= 1.05  # starts just above omega_zeta = 1
    assert high < 1.35  # and is narrow
    assert all(flap_lag[i]["status"] == "ok" for i in range(len(OMEGA)) if OMEGA[i] <= 1.0)
    for w in (1.02, 1.03, 1.04, 1.05):
        assert flap_lag[OMEGA.index(w)]["status"] == "unstable"
