# E3: knee extension exercise with the patello-tibio-femoral knee (thesis §3.3.2, §4.2, Figs 4.7-4.11).
# Femur fixed horizontal (supine). The tibiofemoral knee is first driven quasi-statically to the
# initial flexion; the full knee (patella, PT, QT wrapping the groove, hydroelastic patellofemoral
# contact) then settles there with the rig holding flexion and the quadriceps pulling its initial
# force; the rig releases and the quadriceps forcing function (a documented STAND-IN for
# Caruntu & Hefzy's: a smooth bell, 7 samples, 6th-order polynomial, mean 400 N) extends the knee.
name: extension
description: "E3 knee extension exercise, spherical tibiofemoral knee + patella (M3)"
experiment: extension
knee:
  anatomy: lenhart2015
  articular: spherical
  patella: true
  joint_angular_damping_N_m_s: 2.0
  ligaments:
    condition: intact
extension:
  duration_s: 1.0
  initial_flexion_deg: 89.8
  initial_adduction_deg: 4.0
  initial_internal_rotation_deg: 22.0
  initial_patellar_rotation_deg: 0.25
  initial_patellar_tilt_deg: 0.2
  settle_s: 0.3
  quadriceps_mode: time
  quadriceps_interpolation: polynomial
  quadriceps_mean_N: 400.0
  stop_flexion_deg: 2.0
# The patellar tendon (600 N/mm over 0.1 kg of patella) is an explicit force: 0.5 ms keeps it stable.
plant_config:
  time_step: 0.0005
output:
  sample_period_s: 0.005
