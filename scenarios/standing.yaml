# E6 (first part): standing balance on the full-body model (thesis §3.4, Fig 3.18).
# 80 kg, 1.80 m model from OpenSim gait2354 (sdf/fullbody); revolute knees; the joint servos
# hold the standing posture (ankles dorsiflexed so the centre of mass is over mid-foot), the
# pelvis is free and only the feet's contact spheres touch the ground.
name: standing
description: "E6 standing: the full-body model stands still under its joint controllers for 2 s"
experiment: gait
gait:
  mode: standing
  standing_duration_s: 2.0
  standing_band_mm: 20.0
output:
  sample_period_s: 0.01
