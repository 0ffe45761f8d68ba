# The iliotibial band of lenhart2015.osim (Blankevoort1991Ligament ITB1; Lenhart et al. 2015, OpenSim-JAM,
# Apache-2.0, see LICENSE), as JAM's knee-alone protocols (passive flexion, anterior laxity) have it:
# a three-point path pelvis -> femur_r (via point at the greater trochanter) -> tibia_r. Numbers copied
# verbatim from /work/shared/data/lenhart2015/lenhart2015.osim (the jam-resources copy has the same
# points and stiffness; its slack length differs by 1e-11 m). Points in m in their .osim body frames.
# With the hip locked (JAM's pose, knee_drake.model.rig_muscles) the pelvis -> femur_r segment is rigid,
# so on the knee the band is one straight element femur_r point -> tibia point whose slack length is
# the .osim's minus that segment's length (knee_drake.model.ligament_set.itb_knee_element).
name: ITB1
points:
  - {body: pelvis, location_m: [-0.083709741355701431, 0.053026795268236573, 0.11958534479385918]}
  - {body: femur_r, location_m: [-0.0092521836279087083, -0.0043485263051170932, 0.055513101767452243]}
  - {body: tibia_r, location_m: [0.010889281595096082, -0.031256271245183195, 0.03488603177688189]}
linear_stiffness_N_per_strain: 10000.0
slack_length_m: 0.53512473476561595
# Blankevoort1991Ligament's default transition strain 0.06 = 2 eps1 (the .osim sets none)
eps1: 0.03
