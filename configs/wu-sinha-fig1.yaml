# Wu & Sinha (1994), Fig. 1: flap-lag stability boundaries of an isolated blade
# in the p-omega_zeta plane, powered forward flight, for mu = 0, 0.2, 0.4.
# Parameters from the paper's section 4.1: "gamma = 5, R = 0, C_T/sigma = 0.2, C_D0 = 0.01,
# Z = 0, sigma = 0.05" (the Fig. 1 caption prints sigma = 0.01, a typesetting slip;
# the text gives 0.05). The paper used 20 Chebyshev terms; we ask for a
# tolerance instead. The ranges cover the unstable band (omega_zeta close to p).
# Grid: 26 x 46 (p x omega_zeta) per mu, 3588 points.
name: wu-sinha-fig1
parameters:
  blades: 1
  hinge: flap-lag
  p: {start: 1.0, stop: 1.5, num: 26}
  omega_zeta: {start: 0.2, stop: 2.0, num: 46}
  mu: [0.0, 0.2, 0.4]
  gamma: 5.0
  ct_sigma: 0.2
  sigma: 0.05
  cd0: 0.01
  zeta_beta: 0.0
  zeta_zeta: 0.0
solver:
  method: cheb
  tol: 1.0e-9
output:
  dir: results/wu-sinha-fig1
