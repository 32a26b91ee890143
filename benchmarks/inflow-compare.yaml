# rotorstab compare case for the dynamic-inflow engine measurement (benchmarks/README.md):
# Wu & Sinha's (1994) rotor (flap-lag, p = omega_zeta = 1.2, gamma = 5, C_T/sigma = 0.2,
# sigma = 0.05) at mu = 0.3 with Pitt-Peters inflow, b = 1, 3, 4, 5 (4b + 3 states).
# Set inflow: uniform for the 4b-state systems it is measured beside.
name: inflow-compare
parameters:
  blades: [1, 3, 4, 5]
  mu: 0.3
  inflow: pitt-peters
