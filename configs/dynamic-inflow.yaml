# Dynamic inflow (Pitt & Peters 1981) beside uniform inflow on Wu & Sinha's (1994) rotor:
# lag-flap hinges, exact inertia, moment trim on the periodic orbit, gamma = 5,
# C_T/sigma = 0.2, C_d0 = 0.01, at mu = 0.2. One panel per blade count b = 1, 3, 4; in
# each, the boundary with uniform inflow (the isolated blade: identical for every b) and
# with the three Pitt-Peters states, which couple the blades through the wake (b = 1
# through the periodic nu_s, nu_c; b >= 3 through the collective and first cyclic
# coordinates). sigma = 0.05 as Wu & Sinha's text gives (their Fig. 1 caption says 0.01,
# where the wake coupling, of order sqrt(sigma), is weaker). Uniform-inflow points with
# b >= 3 are computed as one blade (full_mbc: false); pitt-peters always uses the coupled
# 4b + 3-state system.
# Grid: 9 x 15 (p x omega_zeta) per b and inflow, 810 points (about three minutes on a
# loaded 2-core machine, most of it the 405 pitt-peters points and their boundaries).
name: dynamic-inflow
parameters:
  blades: [1, 3, 4]
  inflow: [uniform, pitt-peters]
  hinge: lag-flap
  inertia: exact
  trim: moment-periodic
  p: {start: 1.0, stop: 1.4, num: 9}
  omega_zeta: {start: 0.4, stop: 1.8, num: 15}
  mu: 0.2
  gamma: 5.0
  ct_sigma: 0.2
  sigma: 0.05
  cd0: 0.01
solver:
  method: cheb
  tol: 1.0e-9
output:
  dir: results/dynamic-inflow
