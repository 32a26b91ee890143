# Critical advance ratio against lag frequency for the rotor of Wu & Sinha (1994): one
# blade, p = 1.2, gamma = 5, C_T/sigma = 0.2, sigma = 0.05, C_d0 = 0.01, no structural
# damping, both hinge sequences (Kaza & Kvaternik 1979 kinematics).
#
#     rotorstab onset configs/critical-mu.yaml --vary mu
#
# scans mu over the values below for every omega_zeta and hinge, brackets each change
# of stability and refines it on the model (brentq) to 1e-9 of the range; onset.csv
# and onset.png go to results/critical-mu/. (`rotorstab sweep` on the same file maps
# the exponents against mu instead: exponents.png, one line style per omega_zeta.)
name: critical-mu
parameters:
  blades: 1
  p: 1.2
  omega_zeta: {start: 0.6, stop: 2.0, num: 29}
  mu: {start: 0.0, stop: 0.9, num: 31}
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
  dir: results/critical-mu
