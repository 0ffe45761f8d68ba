# E4 anterior drawer battery (thesis §3.3.2.1, §4.3, Figs 4.12-4.13): 100 N anterior at the tibial
# tuberosity at 0/30/60/90° flexion, intact and ACL-deficient (aACL + pACL removed).
# Flexion is held by the rig (the five other DOF free); the knee is moved to each angle
# quasi-statically from 0° (60°/s), settled (1 s), then loaded (ramp 0.5 s, hold 1 s).
name: drawer_anterior
description: "E4 anterior drawer 100 N at 0/30/60/90°, intact vs no ACL (Figs 4.12-4.13)"
experiment: drawer
knee:
  anatomy: lenhart2015
  articular: spherical
drawer:
  flexion_deg: [0.0, 30.0, 60.0, 90.0]
  load_N: 100.0
  direction: anterior
  conditions: [intact, no_acl]
  ramp_s: 0.5
  hold_s: 1.0
  settle_s: 1.0
output:
  sample_period_s: 0.01
