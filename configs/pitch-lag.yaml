# Pitch-lag coupling K_Pzeta in forward flight (mu = 0.3): the blade pitches down by
# K_Pzeta per radian of lead (K_Pzeta > 0), which feeds the lag motion back into the
# flap and lag aerodynamic moments. One stability boundary per coupling in the
# p-omega_zeta plane; K_Pzeta = 0 is the baseline.
# Grid: 26 x 46 (p x omega_zeta) per K_Pzeta, 3588 points.
name: pitch-lag
parameters:
  blades: 1
  hinge: flap-lag
  p: {start: 1.0, stop: 1.5, num: 26}
  omega_zeta: {start: 0.2, stop: 2.0, num: 46}
  mu: 0.3
  gamma: 5.0
  ct_sigma: 0.2
  sigma: 0.05
  cd0: 0.01
  kp_zeta: [-0.2, 0.0, 0.2]
solver:
  method: cheb
  tol: 1.0e-9
output:
  dir: results/pitch-lag
