# E6 (tracking stage, LifeMOD's "inverse dynamics with motion agents"): the full-body model follows
# subject01's recorded walk (IK, 0.4-1.6 s) with PD joint servos; the pelvis follows the recorded
# pelvis trajectory through a weak trajectory-marker spring; the servo torques are recorded.
# Right knee: a revolute here (the detailed knee replaces it in a later stage).
name: gait_tracking
description: "E6 tracking: full body follows the recorded IK of subject01_walk1 (0.4-1.6 s)"
experiment: gait
gait:
  mode: tracking
  ik_file: subject01_walk1_ik.mot
  start_s: 0.4
  duration_s: 1.2
output:
  sample_period_s: 0.01
