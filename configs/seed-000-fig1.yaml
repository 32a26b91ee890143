# Wu & Sinha (1994), seed 000, Fig. 1: flap-lag stability boundaries of an isolated blade
# in the p-omega_zeta plane, powered forward flight, for mu = 0, 0.2, 0.4.
# Parameters from the seed's section 4.1: "gamma = 5, R = 0, C_T/sigma = 0.2, C_D0 = 0.01,
# Z = 0, sigma = 0.05" (the Fig. 1 caption prints sigma = 0.01, an OCR/typesetting slip;
# the text and MODEL.md give 0.05). The seed used 20 Chebyshev terms; we ask for a
# tolerance instead. The OCR lost the figure's axes: the ranges below cover the region
# where MODEL.md places the unstable band (omega_zeta close to p) with margin.
# Grid: 26 x 46 (p x omega_zeta) per mu, 3588 points.
name: seed-000-fig1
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
  dir: results/seed-000-fig1
