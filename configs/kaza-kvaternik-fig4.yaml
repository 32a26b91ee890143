# Kaza & Kvaternik (1979), "Examination of the flap-lag stability of rigid articulated
# rotor blades", Journal of Aircraft, Fig. 4: effect of the hinge sequence on flap-lag
# stability in HOVER (mu = 0); instability inside the boundaries in the p-omega_zeta plane.
# Flap-lag (solid curves in the paper) against lag-flap (dashed): one panel each here.
# The paper's conclusions this map should show:
#   - lag-flap: no instability at p = 1 for any omega_zeta;
#   - flap-lag: a narrow unstable band at p = 1 just above omega_zeta = 1 (stiff in-plane).
# Rotor parameters: the flap-lag case set of Wu & Sinha (1994) (gamma = 5,
# C_T/sigma = 0.2, C_d0 = 0.01, sigma = 0.05), zero structural damping as in all the
# paper's numerical results ("based on the assumption that the blade has zero
# structural damping"). In hover the coefficients are constant: Phi(2 pi) = exp(2 pi A).
# Grid: 26 x 46 per hinge sequence, 2392 points.
name: kaza-kvaternik-fig4
parameters:
  blades: 1
  p: {start: 1.0, stop: 1.5, num: 26}
  omega_zeta: {start: 0.2, stop: 2.0, num: 46}
  mu: 0.0
  gamma: 5.0
  ct_sigma: 0.2
  sigma: 0.05
  cd0: 0.01
  hinge: [flap-lag, lag-flap]
  zeta_beta: 0.0
  zeta_zeta: 0.0
solver:
  method: cheb
  tol: 1.0e-9
output:
  dir: results/kaza-kvaternik-fig4
