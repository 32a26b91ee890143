# A hingeless (soft in-plane) main-rotor blade, made up for the example: cantilevered at
# a 0.5 m hub arm, a stiffer, heavier root region, uniform outboard, -8° of linear twist,
# 6° collective, the mass centroid 1 cm ahead of the elastic axis. Its first flap and
# lag modes make a rigid blade of p ≈ 1.18 and ω_ζ ≈ 0.77 per rev at 380 rpm.
name: hingeless-blade
radius: 5.0
root: 0.5
rpm: 380
root_condition: cantilever
collective: 0.105          # rad (6°)
chord: 0.27                # m
air_density: 1.225         # kg/m³
lift_slope: 5.7            # 1/rad
stations:
  r:              [0.5,    1.0,    1.5,    5.0]
  mass:           [14.0,   9.0,    6.5,    6.5]         # kg/m
  ei_flap:        [4.5e4,  2.5e4,  1.6e4,  1.6e4]       # N m²
  ei_lag:         [1.4e5,  8.0e4,  5.5e4,  5.5e4]
  gj:             [6.0e4,  4.0e4,  3.0e4,  3.0e4]
  ea:             [4.0e8,  3.0e8,  2.0e8,  2.0e8]       # N
  twist:          [0.0,   -0.0155, -0.031, -0.140]      # rad: -8° over 0.5…5 m
  mass_offset:    [0.0,    0.01,   0.01,   0.01]        # m
  inertia_radius: [0.06,   0.07,   0.075,  0.075]       # m
