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
output:
  sample_period_s: 0.01
# 3 ms SAP steps (docs/contact_speed.md): SAP solves the contact implicitly, the explicit ligament
# forces set the limit (4 ms diverges); the curves stay within 0.035° of internal rotation,
# 0.03 mm and 1.6 N of the finest setting (fine meshes, 1 ms), for a third of the 1 ms cost.
plant_config:
  time_step: 3.0e-3
