# E6 forward stage (LifeMOD's "forward dynamics with trained actuators"): first the tracking stage
# (stiff joint servos follow subject01's IK, weak pelvis trajectory marker) records every joint's
# torque; then the model is driven by those torques as feed-forward with servos at 10 % of the
# stiffness as PD corrections, the same weak pelvis marker. Revolute knees (the detailed right
# knee: --set gait.right_knee=detailed, see docs/gait.md for its status).
name: gait_forward
description: "E6 forward dynamics: recorded tracking torques + 10 % PD corrections, subject01_walk1 0.4-1.6 s"
experiment: gait
gait:
  mode: forward
  start_s: 0.4
  duration_s: 1.2
  forward_gain_fraction: 0.1
output:
  sample_period_s: 0.01
