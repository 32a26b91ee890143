# Kaza & Kvaternik (1979), Journal of Aircraft, Fig. 5: flap-lag stability boundaries
# from Floquet theory for the LAG-FLAP hinge sequence at advance ratios mu = 0.20, 0.40.
# What the paper reports: unlike hover, the unstable region now reaches down to p = 1 and
# includes a very narrow band of parametric instability around omega_zeta = 1 (expected
# wherever omega_zeta is close to a multiple of 1/2 per rev). That band is narrow: the
# omega_zeta spacing here (0.04) resolves the main region; refine around 1.0 to see it.
# Rotor parameters: as for Fig. 4 (the case set of Wu & Sinha 1994: gamma = 5,
# C_T/sigma = 0.2, C_d0 = 0.01, sigma = 0.05), zero structural damping.
# Grid: 26 x 46 per mu, 2392 points.
name: kaza-kvaternik-fig5
parameters:
  blades: 1
  p: {start: 1.0, stop: 1.5, num: 26}
  omega_zeta: {start: 0.2, stop: 2.0, num: 46}
  mu: [0.2, 0.4]
  gamma: 5.0
  ct_sigma: 0.2
  sigma: 0.05
  cd0: 0.01
  hinge: lag-flap
  zeta_beta: 0.0
  zeta_zeta: 0.0
solver:
  method: cheb
  tol: 1.0e-9
output:
  dir: results/kaza-kvaternik-fig5
