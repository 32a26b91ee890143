# Elastic flap-lag coupling in hover (Ormiston & Hodges 1972): the flap and lag
# flexibility is split between a hub part (fraction 1 - R, does not pitch) and a blade
# part (fraction R, pitches with the blade), so the springs couple flap and lag through
# the pitch angle. R = 0 is the baseline (all flexibility at the hub); R = 1 puts it all
# in the blade. One stability boundary per R in the p-omega_zeta plane. R > 0 needs a
# flap spring (p > 1), so the p range starts just above 1.
# Grid: 25 x 46 (p x omega_zeta) per R, 4600 points.
name: elastic-coupling
parameters:
  blades: 1
  hinge: flap-lag
  p: {start: 1.02, stop: 1.5, num: 25}
  omega_zeta: {start: 0.2, stop: 2.0, num: 46}
  mu: 0.0
  gamma: 5.0
  ct_sigma: 0.2
  sigma: 0.05
  cd0: 0.01
  elastic_coupling: [0.0, 0.4, 0.8, 1.0]
solver:
  method: cheb
  tol: 1.0e-9
output:
  dir: results/elastic-coupling
