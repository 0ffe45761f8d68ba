# E1 + E2 with every Lenhart femur-tibia fibre as its own ligament element (55 fibres, set
# lenhart_fibres) instead of the thesis's 12 lumped bundles: quasi-static 0->90° on the spherical
# knee, as passive_flexion_fibres, with every wrap Lenhart gives these fibres: MCLs/MCLd over
# Med_Lig_r and MCLp over Med_LigP_r (tibial ellipsoids, knee_drake.model.wrap_ellipsoid) and the pCAP
# fibres over the femoral cylinder Capsule_r (knee_drake.model.wrap_cylinder). Asks whether the wraps
# guide the tibia's axial rotation (sdf/lenhart2015/README_fibres.md). Not a default.
# (wrapping: lenhart_ellipsoids wraps the MCL only.)
name: passive_flexion_fibres_wrapped
description: "E1/E2 passive flexion 0->90° driven quasi-statically, spherical knee, all 55 Lenhart tibiofemoral fibres, wrapped as Lenhart (MCL ellipsoids, posterior-capsule cylinder)"
experiment: passive_flexion
knee:
  anatomy: lenhart2015
  articular: spherical
  ligaments:
    set: lenhart_fibres
    wrapping: lenhart_all
passive_flexion:
  mode: quasi_static
  target_flexion_deg: 90.0
  sweep_rate_deg_per_s: 15.0
  settle_time_s: 0.5
output:
  sample_period_s: 0.01
# 2 ms SAP steps, as passive_flexion_quasistatic.
plant_config:
  time_step: 2.0e-3
