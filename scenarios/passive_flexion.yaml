# E1 + E2: passive flexion under gravity, as in the thesis (§3.1-3.2, Figs 3.3, 4.3-4.5).
# Femur fixed horizontal (supine); the 0° pose is found by static equilibrium with flexion held;
# then the hold is released and the tibia falls into flexion under gravity.
name: passive_flexion
description: "E1/E2 passive flexion 0->90° under gravity, spherical reference knee (M1)"
experiment: passive_flexion
knee:
  anatomy: lenhart2015
  articular: spherical
  joint_angular_damping_N_m_s: 2.0
  ligaments:
    condition: intact
passive_flexion:
  mode: gravity
  duration_s: 4.0
  settle_time_s: 0.5
output:
  sample_period_s: 0.01
# 2 ms SAP steps: within 0.3° of a 0.1 ms reference and 2x faster than 1 ms; 4 ms diverges
# (benchmarks/speed_accuracy.md).
plant_config:
  time_step: 2.0e-3
