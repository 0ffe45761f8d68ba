# E4 anterior drawer battery with the thesis's foot hold (thesis §3.3.2.1: "a rigid link fixed to
# the ground was created in front of the tibia"; clinically the examiner sits on the forefoot).
# Same protocol as drawer_anterior.yaml (100 N anterior at the tibial tuberosity at 0/30/60/90°,
# intact vs no ACL; moved to the angle at 60°/s, settled 1 s with the flexion rig), then the ankle
# (on the tibial long axis 399 mm below the knee) is tied to the ground at its settled pose by a
# bushing - 1e5 N/m in translation, 1440 N·m/rad about the tibial long axis, free in flexion and
# ab/adduction - the flexion rig is released, the knee settles 1 s, and the load is applied
# (ramp 0.5 s, hold 1 s). See knee_drake/experiments/drawer.py ("The foot hold").
name: drawer_anterior_foot
description: "E4 anterior drawer 100 N at 0/30/60/90° with the foot held, intact vs no ACL (Figs 4.12-4.13)"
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
output:
  sample_period_s: 0.01
