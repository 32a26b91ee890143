# The WADC S-5 scale-model propeller (Magari, Shultz & Murthy 1988, Table 1, from
# Hunter's data): radius 24 in, cantilevered 6 in from the axis, pitch 0 deg at 0.75 R.
# Converted from the table's inch-pound units to SI (1 in = 0.0254 m,
# 1 lb s²/in² = 6894.757293 kg/m, 1 lb in² = 0.002869814657 N m²). The table gives no
# torsion or axial stiffness: the blade is torsionally and axially rigid here, its modes
# the coupled flap-lag bending of the twisted blade. Table 2 measured and computed
# frequencies: docs/blade.md and tests/test_blade.py.
name: s5-blade
radius: 0.6096        # 24 in
root: 0.1524           # 6 in
rpm: 1567
root_condition: cantilever
collective: 0.0
stations:
  r: [0.1524, 0.2032, 0.254, 0.3048, 0.3556, 0.4064, 0.4572, 0.508, 0.5588, 0.6096]
  mass: [7.074021, 4.7987511, 4.5505398, 4.1920124, 3.8886431, 3.6886952, 3.5852738, 3.4887472, 3.4335891, 3.4335891]
  ei_flap: [573.96293, 315.67961, 238.19462, 166.44925, 120.53222, 88.964254, 77.484996, 74.615181, 71.745366, 68.875552]
  ei_lag: [180798.32, 140620.92, 132011.47, 126271.84, 123402.03, 123402.03, 126271.84, 134881.29, 146360.55, 160709.62]
  twist: [0.53232542, 0.43982297, 0.35081118, 0.25830873, 0.16755161, 0.082030475, 0, -0.073303829, -0.13089969, -0.17453293]   # rad (30.5 deg … -10 deg)
