# E6 walking with the detailed right knee (thesis §3.4, §4.4, Figs 4.15-4.21): for each ligament
# condition (intact, no aACL, no ACL) the LifeMOD two-stage run on subject01_walk1 from 0.4 s to
# 2.25 s: the recorded IK (0.4-1.6 s, 97 % of a cycle) continued periodically with the measured
# right-cycle period 1.235 s (recorded unchanged to 1.55 s, a C2 bridge 1.55-1.685 s, then the
# recorded cycle replayed; knee_drake/model/gait_continuation.py), so that one full simulated right
# cycle (heel strike to heel strike) fits in the run. The reference is corrected against the
# floor (knee_drake/gait/ground.py: toes_flat_in_stance, ground_rules): the toes bend
# (MTP) instead of the foot pivoting on the toe tip; where the recorded GRF loads a foot it is
# placed at its static contact deflection under that load (the deflection alone, not added to
# ground_penetration_mm, which put 200 N too many on each touching sphere; both feet in double support); the
# swinging toe clears the floor mid-swing by subject01's measured minimum toe clearance (16 mm,
# toe-tip markers). Without these the right heel struck 0.19 s late (no double support) and the
# detailed-knee runs hit the floor with the swinging toe in mid-stance:
# tracking stage (stiff joint servos follow the IK, weak pelvis marker; records the joint
# torques), then forward dynamics driven by those torques + servos at 10 % stiffness. The right
# knee is the Lenhart spherical knee (6-DOF tibia, 12 bundles, condyle contact): its flexion is the
# trained knee actuator, its five other coordinates are free. The muscles that cross the knee
# (quadriceps via the patellar tendon, medial/lateral hamstrings, gastrocnemius heads, gracilis,
# sartorius, TFL; gait2354 lines) act as trained length servos about the intact knee's passive
# path with a co-contraction tone of 20 % Fmax while the recorded foot is loaded and 5 % in swing
# (docs/gait.md explains the diagnosis and the choice). The muscles are
# "trained" on the normal knee for every condition, as in the thesis.
# Load transfer at the heel strike / left toe-off (issue 7 follow-up, measured per contact sphere;
# benchmarks/gait.md): the first vertical GRF peak was a one-frame spike from three causes, each
# removed at its source: (1) the reference's centre of mass accelerated upwards at +0.58 g at the
# left toe-off where the measured force says +0.12 g (geometry alone sets the pelvis height):
# com_height: recorded_grf puts the COM on the path the measured total GRF implies (Newton);
# (2) SAP's linear Kelvin-Voigt contact (damping = relaxation time x stiffness = 2000 N s/m per
# sphere) jumps by c*v at touchdown: the toe sphere, landing at ~0.2 m/s as the foot rolls flat,
# took 374 N within one 2 ms sample while the heel carried 870 N (the 1.58 BW spike);
# the "lagged" approximation uses the spheres' declared Hunt-Crossley dissipation (2 s/m, damping
# proportional to penetration, no force step; sdf/fullbody/README.md). (3) The COM rule changes
# the sagittal leg angles and alone pitches the foot ~2 deg past subject01's flat (forefoot slap):
# foot_pitch: recorded keeps the loaded foot on the subject's pitch (heel/toe-tip markers).
# (4) Likewise forward: the odometry reference's COM accelerated at +0.46 g where the measured AP
# force says +0.17 g: com_forward: recorded_grf (COM on the AP-force path, loaded feet fixed).
# (5) Heel-off (issue 17 item 4, docs/gait.md "Cycle time"): the marker pitch lifted the loaded
# heel 0.1-0.2 s before subject01's centre of pressure reached the metatarsal heads (the markers'
# pitch includes the heel and forefoot pads' deformation, which this model's contact springs make
# themselves); the stiff body then rolled back onto its heel, pitched back ~2.6 deg and the swing
# heel landed late. heel_off: cop keeps the heel on the floor until the measured CoP reaches this
# model's metatarsal heads.
plant_config:
  discrete_contact_approximation: lagged
name: gait_acl
description: "E6 walking with the detailed knee: intact / no aACL / no ACL, tracking then forward dynamics, one full gait cycle (periodic continuation of the IK)"
experiment: gait
gait:
  mode: forward
  right_knee: detailed
  start_s: 0.4
  duration_s: 1.85
  continuation: periodic
  continuation_blend_s: 0.05
  toes: flat_in_stance
  double_support: loaded_feet_on_ground
  stance_deflection: true
  swing_clearance: recorded
  double_support_smooth_s: 0.02
  com_height: recorded_grf
  foot_pitch: recorded
  com_forward: recorded_grf
  heel_off: cop
  forward_gain_fraction: 0.1
  conditions: [intact, no_aacl, no_acl]
  knee_muscle_tone_stance: 0.2
  knee_muscle_tone_swing: 0.05
output:
  sample_period_s: 0.01
