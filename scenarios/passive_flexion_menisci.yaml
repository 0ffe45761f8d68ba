# E1 + E2 on the mesh-contact knee with both menisci of Smith et al. 2019 (knee.menisci: true;
# sdf/lenhart2015/menisci/README.md): meniscus bodies on free joints from the tibia, their 15
# ligaments, hydroelastic meniscus-femur / meniscus-tibia contact, started at their settled pose.
# Quasi-static sweep as passive_flexion_mesh; the summary adds the meniscal share of the femoral
# load at 0/30/60/90° and each meniscus's excursion (summary "menisci").
name: passive_flexion_menisci
description: "E1/E2 passive flexion 0->90° (quasi-static) on the mesh knee with both menisci"
experiment: passive_flexion
knee:
  anatomy: lenhart2015
  articular: mesh
  menisci: true
passive_flexion:
  mode: quasi_static
  target_flexion_deg: 90.0
  sweep_rate_deg_per_s: 15.0
  settle_time_s: 0.5
output:
  sample_period_s: 0.01
