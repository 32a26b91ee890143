# The hingeless blade of hingeless-blade.yaml on a rotor, swept over rotor speed: each
# point's p and omega_zeta are the blade's first flap and lag frequencies per rev at its
# rpm (rotating-blade finite element), gamma its Lock number (the blade file gives chord,
# air density and lift slope). One blade, flap-lag, high thrust, hover and mu = 0.3.
#
#     rotorstab sweep configs/hingeless-rotor-rpm.yaml
#
# points.csv has an rpm column; exponents.png shows the modes against rpm, path.png the
# blade's path through the p-omega_zeta plane coloured by stability. In hover the lag
# mode goes unstable near 136 rpm, where omega_zeta comes down to p; near 145 rpm the
# first flap and lag modes veer and exchange character (the path jumps there).
name: hingeless-rotor-rpm
blade: hingeless-blade.yaml        # relative to this file
parameters:
  blades: 1
  hinge: flap-lag
  rpm: {start: 100, stop: 300, num: 21}
  mu: [0.0, 0.3]
  ct_sigma: 0.3
  sigma: 0.05
  cd0: 0.01
solver:
  method: cheb
  tol: 1.0e-9
output:
  dir: results/hingeless-rotor-rpm
