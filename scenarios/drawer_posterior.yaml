# Posterior drawer (PCL test): 100 N posterior at the tibial tuberosity at 90° flexion, intact vs
# PCL-deficient (aPCL + pPCL removed).
name: drawer_posterior
description: "Posterior drawer 100 N at 90°, intact vs no PCL"
experiment: drawer
knee:
  anatomy: lenhart2015
  articular: spherical
drawer:
  flexion_deg: [90.0]
  load_N: 100.0
  direction: posterior
  conditions: [intact, no_pcl]
  hold_s: 1.0
  settle_s: 1.0
output:
  sample_period_s: 0.01
