# E4 anterior drawer battery (thesis §3.3.2.1, §4.3, Figs 4.12-4.13): 100 N anterior at the tibial
# tuberosity at 0/30/60/90° flexion, intact and ACL-deficient (aACL + pACL removed), with the
# thesis's foot hold ("a rigid link fixed to the ground was created in front of the tibia";
# clinically the examiner sits on the forefoot). The knee is moved to each angle quasi-statically
# from 0° (60°/s) by the flexion rig and settled (1 s); then the ankle (on the tibial long axis
# 399 mm below the knee) is tied to the ground at its settled pose by a bushing - 1e5 N/m in
# translation, 1440 N·m/rad about the tibial long axis, free in flexion and ab/adduction - the
# flexion rig is released, the knee settles 0.5 s, and the load is applied (ramp 0.5 s, hold 0.5 s).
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
  # 0.5 s (was 1 s): in every sub-test the knee moved < 0.0005 mm / 0.0005 deg over the last 0.5 s
  # of the 1 s foot-held settle and of the 1 s loaded hold; the results moved <= 0.003 mm
  # (docs/battery_speed.md). The settled flag checks both windows on every run.
  hold_s: 0.5
  settle_s: 1.0
  restraint: foot
  foot_settle_s: 0.5
  sectioning: [no_acl]
output:
  sample_period_s: 0.01
# 2 ms (the plant default 1 ms): the foot hold's dampings scale with the step (explicit bushing,
# knee_drake.systems.drawer_rig.foot_damping); against 1 ms every translation within 0.01 mm,
# bundle force 0.25 N (docs/battery_speed.md).
plant_config:
  time_step: 0.002
