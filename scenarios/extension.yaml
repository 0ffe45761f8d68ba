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
  # The PT as three compliant distance constraints that SAP solves implicitly, so the patella no
  # longer needs a 0.5 ms step (the explicit tendon: 600 N/mm on 0.1 kg, stable below ~0.8 ms).
  # Bilateral: the medial element, slack for the first ~35 ms after the release in the explicit
  # model, pushes <= 5.5 N there. Measured against explicit at 0.5 ms: docs/battery_speed.md.
  patellar_tendon: implicit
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
# 2 ms: the largest stable step (3 ms: the explicit ligaments diverge in the approach, oMCL strain
# 0.26 at t = 0.018 s); against 0.5 ms the extension lags by <= 0.9 ms (docs/battery_speed.md).
plant_config:
  time_step: 0.002
output:
  sample_period_s: 0.005
