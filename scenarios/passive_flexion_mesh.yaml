# E1 + E2 on the mesh-contact knee: real articular geometry (Lenhart femur subchondral surface +
# a cartilage layer, rigid) against compliant hydroelastic tibial cartilage (E = 10 MPa, nu = 0.45,
# 3 mm; sdf/lenhart2015/README_mesh.md), same ligaments as the spherical knee. Quasi-static sweep:
# flexion driven at 15°/s from the equilibrium 0° pose, secondary motion free.
name: passive_flexion_mesh
description: "E1/E2 passive flexion 0->90° (quasi-static) on the hydroelastic mesh-contact knee"
experiment: passive_flexion
knee:
  anatomy: lenhart2015
  articular: mesh
passive_flexion:
  mode: quasi_static
  target_flexion_deg: 90.0
  sweep_rate_deg_per_s: 15.0
  settle_time_s: 0.5
  # The rig's damping split so that SAP takes it implicitly (knee_drake.systems.flexion_drive): the
  # explicit -kd w_z limited the step to 3 ms (kd h / I_eff = 2.4 at 4 ms; docs/contact_speed.md).
  drive_damping: implicit
output:
  sample_period_s: 0.01
# 5 ms SAP steps (docs/contact_speed.md): SAP solves the contact implicitly and, with the split rig
# damping, no explicit force limits 5 ms (the ligaments' explicit limit is 6.8-10.7 ms); against the
# finest setting (fine meshes, 1 ms) the 0-90° curves stay within 0.08° of internal rotation,
# 0.04° of adduction, 0.16 mm and 3.8 N, for ~1.5x less CPU than 3 ms with the explicit rig.
plant_config:
  time_step: 5.0e-3
