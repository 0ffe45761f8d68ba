# ACL reconstruction what-if: tibial tunnel placement x graft length, on the anterior drawer at
# 30° (Lachman position) and 90°, intact knee with the aACL and pACL bundles edited as the graft.
#   knee-drake sweep sweeps/acl_graft.yaml --workers 2          (9 cases, ~2 min on 2 cores)
#   knee-drake sweep acl_graft --set drawer.settle_s=0.3 --set drawer.hold_s=0.3   (quicker)
# The tunnel offset moves both bundles' tibial attachment along the tibial +x (anterior) axis;
# the graft length scales both bundles' slack length (< 1 = tensioned tighter).
name: acl_graft
description: "ACL graft: tibial tunnel offset (anterior +) x graft slack length, drawer at 30/90°"
base:
  scenario: drawer_anterior
  set:
    - drawer.flexion_deg=[30, 90]
    - drawer.conditions=[intact]
    - "knee.ligaments.edits=[{bundle: aACL}, {bundle: pACL}]"
    - output.plots=false
parameters:
  grid:
    - name: tunnel_offset_mm
      keys:
        - knee.ligaments.edits[0].tibia_offset_mm[0]
        - knee.ligaments.edits[1].tibia_offset_mm[0]
      values: [-5.0, 0.0, 5.0]
      unit: mm
    - name: graft_slack_scale
      keys:
        - knee.ligaments.edits[0].slack_length_scale
        - knee.ligaments.edits[1].slack_length_scale
      values: [0.95, 1.0, 1.05]
  # Other what-ifs use the same edit keys, e.g. a graft replacing both bundles, or a removal:
  # zip:
  #   - {name: graft_k, keys: ["knee.ligaments.edits[0].graft_stiffness_N_per_strain",
  #                            "knee.ligaments.edits[1].graft_stiffness_N_per_strain"], values: [2000.0, 4000.0]}
  #   - {name: graft_pretension, keys: ["knee.ligaments.edits[0].graft_pretension_N",
  #                                     "knee.ligaments.edits[1].graft_pretension_N"], values: [20.0, 40.0]}
  # grid:
  #   - {name: remove_aACL, key: "knee.ligaments.edits[0].remove", values: [false, true]}
metrics:
  - name: anterior_translation_30
    path: table[condition=intact,flexion_deg=30].translation_mm
    unit: mm
  - name: anterior_translation_90
    path: table[condition=intact,flexion_deg=90].translation_mm
    unit: mm
  - name: graft_force_aACL_30
    path: table[condition=intact,flexion_deg=30].bundle_forces_N.aACL
    unit: N
  - name: graft_force_pACL_30
    path: table[condition=intact,flexion_deg=30].bundle_forces_N.pACL
    unit: N
  - name: acl_load_share_30
    path: table[condition=intact,flexion_deg=30].acl_load_share
  - name: internal_rotation_change_30
    path: table[condition=intact,flexion_deg=30].internal_rotation_change_deg
    unit: deg
analysis:
  plots:
    - {kind: heatmap, metric: anterior_translation_30, x: tunnel_offset_mm, y: graft_slack_scale}
    - {kind: heatmap, metric: anterior_translation_90, x: tunnel_offset_mm, y: graft_slack_scale}
    - {kind: line, metric: anterior_translation_30, x: tunnel_offset_mm, y: graft_slack_scale}
    - {kind: heatmap, metric: graft_force_pACL_30, x: tunnel_offset_mm, y: graft_slack_scale}
