# Kaza & Kvaternik (1979, J. Aircraft), Fig. 6: lag-mode damping against advance ratio for
# the LAG-FLAP hinge sequence at p = 1.15, omega_zeta = 1.40 (the figure's caption).
# The paper plots mu from 0 to about 0.5 ("through mu = 0.50") and the onset of instability
# where the least-damped (lag) exponent crosses zero. No p-omega_zeta plane here, so the
# output is exponents.png: real parts of the exponents against mu, nu = 0 marked.
# The paper's three lag modes (collective, low- and high-frequency cyclic) come from the
# nonrotating frame of a 3-blade rotor; with identical uncoupled blades their Floquet
# damping is the single blade's (docs/model.md, "Multi-blade coordinates"), so one blade
# suffices for the Floquet curve.
# Rotor parameters: as for Figs. 4-5 (gamma = 5, C_T/sigma = 0.2, C_d0 = 0.01,
# sigma = 0.05, the set of Wu & Sinha 1994), zero structural damping.
name: kaza-kvaternik-fig6
parameters:
  blades: 1
  p: 1.15
  omega_zeta: 1.40
  mu: {start: 0.0, stop: 0.5, num: 51}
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
  dir: results/kaza-kvaternik-fig6
