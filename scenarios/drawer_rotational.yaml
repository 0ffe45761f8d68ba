# E5 rotational drawer at 90° (thesis §3.3.2.1, Fig 4.14): an axial torque about the tibial long
# axis is applied first (internal +5 N·m or external -5 N·m; 0 = the plain drawer for reference),
# held, then the 100 N anterior drawer load. The thesis's "200 N rotational force at the tibial
# centre of mass" has no lever arm (the COM lies on the long axis); we read it as 200 N acting
# tangentially at 25 mm from the axis (about half the width of the proximal tibia): 5 N·m, also the
# torque commonly used in in-vitro rotatory laxity testing.
name: drawer_rotational
description: "E5 rotational drawer at 90°: +-5 N·m axial torque then 100 N anterior, intact vs no ACL (Fig 4.14)"
experiment: drawer
knee:
  anatomy: lenhart2015
  articular: spherical
drawer:
  flexion_deg: [90.0]
  load_N: 100.0
  direction: anterior
  axial_torques_N_m: [0.0, 5.0, -5.0]
  torque_ramp_s: 0.5
  conditions: [intact, no_acl]
  hold_s: 1.0
  settle_s: 1.0
output:
  sample_period_s: 0.01
# 2 ms (the plant default 1 ms): no foot hold here (its explicit axial bushing, 1440 N·m/rad on
# the tibia's small axial inertia, is what keeps drawer_anterior at 1 ms: it diverges at 2 ms);
# against 1 ms every translation within 0.007 mm, rotation 0.005 deg, hold force 0.005 N
# (docs/battery_speed.md).
plant_config:
  time_step: 0.002
