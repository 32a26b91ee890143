# Smoke test: a tiny p-omega_zeta map at two advance ratios that runs in a few seconds.
# The Wu & Sinha (1994) rotor (gamma = 5, C_T/sigma = 0.2, C_d0 = 0.01, sigma = 0.05, flap-lag,
# one blade); a coarse 6 x 8 grid around the unstable band omega_zeta ~ p (docs/model.md).
name: smoke
parameters:
  blades: 1
  hinge: flap-lag
  p: {start: 1.0, stop: 1.5, num: 6}
  omega_zeta: {start: 0.6, stop: 2.0, num: 8}
  mu: [0.0, 0.3]
  gamma: 5.0
  ct_sigma: 0.2
  sigma: 0.05
  cd0: 0.01
solver:
  method: cheb
  tol: 1.0e-8
output:
  dir: results/smoke
