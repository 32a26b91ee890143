# Wu & Sinha (1994), Fig. 1: flap-lag stability boundaries of an isolated blade in the
# p-omega_zeta plane, powered forward flight, for mu = 0, 0.2, 0.4.
# Their model (eq. 15) is the lag-flap hinge sequence (cos^2(beta) zeta'', the cos(beta)
# on the lag moment) with exact inertia, and their moment trim keeps the cyclic lag
# response: the trim state is the periodic orbit with the first flap harmonics zero
# (trim: moment-periodic). Parameters from their section 4.1: "gamma = 5, R = 0,
# C_T/sigma = 0.2, C_D0 = 0.01, Z = 0"; sigma = 0.01 as the Fig. 1 caption gives (the
# text says 0.05). They used 20 Chebyshev terms; we ask for a tolerance instead.
# The ranges cover the unstable band around omega_zeta ~ p.
# Grid: 26 x 46 (p x omega_zeta) per mu, 3588 points.
name: wu-sinha-fig1
parameters:
  blades: 1
  hinge: lag-flap
  inertia: exact
  trim: moment-periodic
  p: {start: 1.0, stop: 1.5, num: 26}
  omega_zeta: {start: 0.2, stop: 2.0, num: 46}
  mu: [0.0, 0.2, 0.4]
  gamma: 5.0
  ct_sigma: 0.2
  sigma: 0.01
  cd0: 0.01
  zeta_beta: 0.0
  zeta_zeta: 0.0
  elastic_coupling: 0.0
solver:
  method: cheb
  tol: 1.0e-9
output:
  dir: results/wu-sinha-fig1
