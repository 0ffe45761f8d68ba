# E1 + E2, quasi-static variant: flexion driven slowly by the rig (15°/s) from the equilibrium
# 0° pose to 90°, the five secondary coordinates free. Removes the fall's dynamics from the
# kinematics-vs-flexion curves.
name: passive_flexion_quasistatic
description: "E1/E2 passive flexion 0->90° driven quasi-statically, spherical reference knee (M1)"
experiment: passive_flexion
knee:
  anatomy: lenhart2015
  articular: spherical
passive_flexion:
  mode: quasi_static
  target_flexion_deg: 90.0
  sweep_rate_deg_per_s: 15.0
  settle_time_s: 0.5
output:
  sample_period_s: 0.01
# 2 ms SAP steps: within 0.3° of a 0.1 ms reference and 2x faster than 1 ms; 4 ms diverges
# (benchmarks/speed_accuracy.md).
plant_config:
  time_step: 2.0e-3
