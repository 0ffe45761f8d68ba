# Anterior laxity as OpenSim-JAM's own example does it on the same Lenhart knee
# (jam-resources matlab/example/PassiveKneeLaxity/AnteriorLaxity: supine, knee flexed to 25°,
# 100 N anterior on the tibia 10 cm below the tibia_proximal_r origin, "similar to KT-1000"), here
# with the flexion-only rig (flexion held, five DOF free). The Lenhart model in COMAK translates
# ~7.7 mm intact (knee_tx, read from the example's published plot); the thesis's band is ~3 mm
# (docs/subject_validation.md). A comparison with the anatomy's reference implementation, not a
# thesis figure.
name: drawer_jam_protocol
description: "Anterior laxity with OpenSim-JAM's protocol (25°, 100 N, 10 cm below the tibial origin), intact vs no ACL"
experiment: drawer
knee:
  anatomy: lenhart2015
  # lenhart2015.osim's SpringGeneralizedForce dampers on each knee_r coordinate (flexion 0.1,
  # adduction / rotation 5 N·m·s/rad, translations 200 N·s/m; knee_drake.systems.coordinate_dampers)
  # in place of the default isotropic joint damping 2 N·m·s/rad
  coordinate_dampers: lenhart
  joint_angular_damping_N_m_s: 0.0
  articular: spherical
drawer:
  # As JAM prescribes knee_flex_r: the rig's torque is the flexion coordinate's generalized force
  # alone (docs/jam_audit.md, "The rig as adopted"; session 7, all JAM-protocol scenarios).
  flexion_drive: coordinate
  flexion_deg: [25.0]
  load_N: 100.0
  direction: anterior
  load_point_mm: [0.0, -100.0, 0.0]
  conditions: [intact, no_acl]
  ramp_s: 0.5
  hold_s: 1.0
  settle_s: 1.0
  restraint: flexion
output:
  sample_period_s: 0.01
