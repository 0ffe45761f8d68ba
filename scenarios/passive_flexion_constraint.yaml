# E1 + E2 on the derived constraint-based knee (M2, thesis §3.1): the femoral condyles are the
# sphere chains traced by the 4-link mechanism (sdf/lenhart2015/knee_constraint_based.sdf, made by
# tools/generate_constraint_condyles.py), in point contact with the plateau boxes; the links are
# replaced by the 12 ligament bundles. Flexion driven quasi-statically (15°/s), 5 DOF free.
name: passive_flexion_constraint
description: "E1/E2 passive flexion 0->90° driven quasi-statically, constraint-based derived knee (M2)"
experiment: passive_flexion
knee:
  anatomy: lenhart2015
  articular: constraint_based
passive_flexion:
  mode: quasi_static
  target_flexion_deg: 90.0
  sweep_rate_deg_per_s: 15.0
  settle_time_s: 0.5
output:
  sample_period_s: 0.01
