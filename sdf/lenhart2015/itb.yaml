# ITB1, the iliotibial band of lenhart2015.osim (and smith2019.osim, identical block): a
# Blankevoort1991Ligament pelvis -> femur_r -> tibia_r, the one tibiofemoral force of the .osim's 76
# fibres that ligament_fibres.csv leaves out (it starts on the pelvis, README_fibres.md).
# Source: /work/shared/data/lenhart2015/lenhart2015.osim, <Blankevoort1991Ligament name="ITB1">
# (PathPoints ITB1-P1..P3, linear_stiffness, slack_length); reference strain 0.02 from
# JKRLfbkid.msl (beginmuscle ITB_r, ReferenceStrain 0.02), as lenhart2015_ligaments.csv row ITB1.
# Apache-2.0 (lenhart2015/LICENSE). Points in m in each body's own Lenhart frame.
name: ITB1
points:
  - {body: pelvis, location_m: [-0.083709741355701431, 0.053026795268236573, 0.11958534479385918]}
  - {body: femur_r, location_m: [-0.0092521836279087083, -0.0043485263051170932, 0.055513101767452243]}
  - {body: tibia_r, location_m: [0.010889281595096082, -0.031256271245183195, 0.03488603177688189]}
linear_stiffness_N_per_strain: 10000.0
slack_length_m: 0.53512473476561595
reference_strain: 0.02
