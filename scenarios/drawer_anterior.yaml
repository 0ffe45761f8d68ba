# E4 anterior drawer battery (thesis §3.3.2.1, §4.3, Figs 4.12-4.13): 100 N anterior at the tibial
# tuberosity at 0/30/60/90° flexion, intact and ACL-deficient (aACL + pACL removed), with the
# thesis's foot hold ("a rigid link fixed to the ground was created in front of the tibia";
# clinically the examiner sits on the forefoot). The knee is moved to each angle quasi-statically
# from 0° (60°/s) by the flexion rig and settled (1 s); then the ankle (on the tibial long axis
# 399 mm below the knee) is tied to the ground at its settled pose by a bushing - 1e5 N/m in
# translation, 1440 N·m/rad about the tibial long axis, free in flexion and ab/adduction - the
# flexion rig is released, the knee settles 1 s, and the load is applied (ramp 0.5 s, hold 1 s).
# See docs/drawer_findings.md ("The foot hold"). Why the foot hold is the default (and
# the flexion-only rig, drawer_anterior_flexion.yaml, the alternative): benchmarks/drawer_battery.md.
# Sequential sectioning (Butler et al. 1980): the no-ACL knee is then driven (displacement
# control) to the intact knee's 100 N translation at each angle; the force drop is the ACL's share
# of the anterior restraint (docs/drawer_findings.md, sequential sectioning).
name: drawer_anterior
description: "E4 anterior drawer 100 N at 0/30/60/90° (foot held), intact vs no ACL, ACL share by sectioning (Figs 4.12-4.13)"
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
  restraint: foot
  foot_settle_s: 1.0
  sectioning: [no_acl]
output:
  sample_period_s: 0.01
