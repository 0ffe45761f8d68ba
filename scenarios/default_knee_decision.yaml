# Which knee is the default (docs/default_knee.md): quasi-static passive flexion 0->90° on all three
# tibiofemoral variants (spherical M1, constraint-based M2, hydroelastic mesh contact), each
# against the MISSION.md §6 bands, one plot per quantity with every model.
name: default_knee_decision
description: "Spherical vs constraint-based vs mesh-contact knee in passive flexion: the default-knee measurement"
experiment: model_comparison
knee:
  anatomy: lenhart2015
comparison:
  articular: [spherical, constraint_based, mesh]
passive_flexion:
  mode: quasi_static
  target_flexion_deg: 90.0
  sweep_rate_deg_per_s: 15.0
  settle_time_s: 0.5
output:
  sample_period_s: 0.01
