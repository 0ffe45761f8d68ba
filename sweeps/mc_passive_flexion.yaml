# Monte Carlo: every bundle's slack length (uniform +-5 %) and stiffness (uniform +-20 %), on
# passive flexion 0->90° (E1, the quasi-static variant: flexion driven to 90° so that every case
# has the "at 90°" values; under gravity about half the perturbed knees stop short of 90°):
# spread and sensitivity of peak internal rotation, peak adduction and the translations at 90°.
#   knee-drake sweep sweeps/mc_passive_flexion.yaml --workers 2      (30 cases, ~3 min on 2 cores, ~9 s per case)
#   knee-drake sweep mc_passive_flexion --samples 4 --set passive_flexion.target_flexion_deg=20   (smoke)
# Edits [0..11] are the 12 bundles in the order below; the samples are seeded (reproducible).
name: mc_passive_flexion
description: "Monte Carlo of the 12 bundles' slack length (+-5 %) and stiffness (+-20 %), passive flexion"
base:
  scenario: passive_flexion_quasistatic
  set:
    - "knee.ligaments.edits=[{bundle: aACL}, {bundle: pACL}, {bundle: aPCL}, {bundle: pPCL}, {bundle: aMCL}, {bundle: dMCL}, {bundle: oMCL}, {bundle: LCL}, {bundle: pCAPm}, {bundle: pCAPl}, {bundle: OPL}, {bundle: APL}]"
    - output.plots=false
parameters:
  random:
    samples: 30
    seed: 2026
    method: lhs
    parameters:
      - {name: aACL_slack, key: "knee.ligaments.edits[0].slack_length_scale", distribution: uniform, low: 0.95, high: 1.05}
      - {name: pACL_slack, key: "knee.ligaments.edits[1].slack_length_scale", distribution: uniform, low: 0.95, high: 1.05}
      - {name: aPCL_slack, key: "knee.ligaments.edits[2].slack_length_scale", distribution: uniform, low: 0.95, high: 1.05}
      - {name: pPCL_slack, key: "knee.ligaments.edits[3].slack_length_scale", distribution: uniform, low: 0.95, high: 1.05}
      - {name: aMCL_slack, key: "knee.ligaments.edits[4].slack_length_scale", distribution: uniform, low: 0.95, high: 1.05}
      - {name: dMCL_slack, key: "knee.ligaments.edits[5].slack_length_scale", distribution: uniform, low: 0.95, high: 1.05}
      - {name: oMCL_slack, key: "knee.ligaments.edits[6].slack_length_scale", distribution: uniform, low: 0.95, high: 1.05}
      - {name: LCL_slack, key: "knee.ligaments.edits[7].slack_length_scale", distribution: uniform, low: 0.95, high: 1.05}
      - {name: pCAPm_slack, key: "knee.ligaments.edits[8].slack_length_scale", distribution: uniform, low: 0.95, high: 1.05}
      - {name: pCAPl_slack, key: "knee.ligaments.edits[9].slack_length_scale", distribution: uniform, low: 0.95, high: 1.05}
      - {name: OPL_slack, key: "knee.ligaments.edits[10].slack_length_scale", distribution: uniform, low: 0.95, high: 1.05}
      - {name: APL_slack, key: "knee.ligaments.edits[11].slack_length_scale", distribution: uniform, low: 0.95, high: 1.05}
      - {name: aACL_stiffness, key: "knee.ligaments.edits[0].stiffness_scale", distribution: uniform, low: 0.8, high: 1.2}
      - {name: pACL_stiffness, key: "knee.ligaments.edits[1].stiffness_scale", distribution: uniform, low: 0.8, high: 1.2}
      - {name: aPCL_stiffness, key: "knee.ligaments.edits[2].stiffness_scale", distribution: uniform, low: 0.8, high: 1.2}
      - {name: pPCL_stiffness, key: "knee.ligaments.edits[3].stiffness_scale", distribution: uniform, low: 0.8, high: 1.2}
      - {name: aMCL_stiffness, key: "knee.ligaments.edits[4].stiffness_scale", distribution: uniform, low: 0.8, high: 1.2}
      - {name: dMCL_stiffness, key: "knee.ligaments.edits[5].stiffness_scale", distribution: uniform, low: 0.8, high: 1.2}
      - {name: oMCL_stiffness, key: "knee.ligaments.edits[6].stiffness_scale", distribution: uniform, low: 0.8, high: 1.2}
      - {name: LCL_stiffness, key: "knee.ligaments.edits[7].stiffness_scale", distribution: uniform, low: 0.8, high: 1.2}
      - {name: pCAPm_stiffness, key: "knee.ligaments.edits[8].stiffness_scale", distribution: uniform, low: 0.8, high: 1.2}
      - {name: pCAPl_stiffness, key: "knee.ligaments.edits[9].stiffness_scale", distribution: uniform, low: 0.8, high: 1.2}
      - {name: OPL_stiffness, key: "knee.ligaments.edits[10].stiffness_scale", distribution: uniform, low: 0.8, high: 1.2}
      - {name: APL_stiffness, key: "knee.ligaments.edits[11].stiffness_scale", distribution: uniform, low: 0.8, high: 1.2}
metrics:
  - {name: peak_internal_rotation, path: internal_rotation_deg.peak, unit: deg}
  - {name: peak_adduction, path: adduction_deg.peak, unit: deg}
  - {name: internal_rotation_at_90, path: internal_rotation_deg.at_90, unit: deg}
  - {name: posterior_shift_at_90, path: reference_point_at_90_mm.posterior, unit: mm}
  - {name: proximal_shift_at_90, path: reference_point_at_90_mm.proximal, unit: mm}
  - {name: medial_shift_at_90, path: reference_point_at_90_mm.medial, unit: mm}
  - {name: max_strain, path: max_strain_overall}
  - {name: max_contact_force, path: contact_N.max_total, unit: N}
