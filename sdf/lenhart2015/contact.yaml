# Lenhart 2015 spherical-knee contact primitives (thesis model M1 stand-in).
# Written by tools/derive_lenhart2015.py - do not edit by hand; edit fit_regions in a copy and
# rerun with --regions <copy> instead.
#
# STAND-IN: the thesis took its condyle spheres and plateau planes from Abdel-Rahman & Hefzy (1998),
# which is not public. These are least-squares fits to the Lenhart et al. 2015 (OpenSim-JAM,
# Apache-2.0) meshes: spheres to femur subchondral-bone face centroids
# (geometry/lenhart2015-R-femur-subchondral-bone.stl), planes to superior tibial-cartilage face
# centroids (geometry/lenhart2015-R-tibia-cartilage.stl). Fit functions: knee_drake/data/anatomy_fit.py.
# Frames: centres in femur_distal_r, plateaus in tibia_proximal_r (they coincide at the 0 deg
# reference pose). mm, +x anterior, +y superior, +z lateral; medial is z < 0.

condyles:
  medial:
    centre_mm: [4.140, 3.640, -22.346]          # femur_distal_r
    radius_mm: 23.894      # fitted sphere through the subchondral bone
    cartilage_offset_mm: 2.723  # radius increase so the sphere just touches its plateau plane at 0 deg (stands in for femoral cartilage); collision radius = 26.617 mm
    rms_mm: 1.197          # rms of |p - c| - R over the fitted face centroids
    n_faces: 4426
    fit_region: medial_condyle
  lateral:
    centre_mm: [3.055, 4.565, 25.003]          # femur_distal_r
    radius_mm: 24.196      # fitted sphere through the subchondral bone
    cartilage_offset_mm: 1.647  # radius increase so the sphere just touches its plateau plane at 0 deg (stands in for femoral cartilage); collision radius = 25.843 mm
    rms_mm: 1.014          # rms of |p - c| - R over the fitted face centroids
    n_faces: 4328
    fit_region: lateral_condyle

plateaus:
  # point = centroid of the fitted faces (lies in the plane); normal = unit, pointing superior.
  # The collision is a box whose top face lies in the plane: local x = anterior (+x) projected into
  # the plane, local y = normal, local z = x cross normal (~lateral). box_centre_mm (in the plane) and
  # half_extents_mm = the smallest rectangle on those axes covering the fitted face centroids, widened
  # by the region's margin_mm on every side; the box's top face is that rectangle.
  medial:
    point_mm: [1.843, -23.024, -17.062]            # tibia_proximal_r
    normal: [-0.134050, 0.965711, -0.222337]
    axis1: [0.990975, 0.130632, -0.030076]             # in-plane, ~anterior
    axis2: [0.000000, 0.224362, 0.974506]             # in-plane, ~lateral
    box_centre_mm: [2.005, -23.147, -17.696]       # centre of the box's top face (in the plane)
    half_extents_mm: [21.996, 14.822]     # along axis1, axis2
    thickness_mm: 10.0        # collision box depth below the plane (modelling choice)
    rms_mm: 0.972              # rms perpendicular distance of the fitted centroids
    posterior_slope_deg: 7.90   # atan(-n_x/n_y), + = plateau falls posteriorly
    n_faces: 3801
    fit_region: medial_plateau
  lateral:
    point_mm: [0.035, -21.344, 20.522]            # tibia_proximal_r
    normal: [-0.099968, 0.973684, 0.204804]
    axis1: [0.994991, 0.097828, 0.020577]             # in-plane, ~anterior
    axis2: [0.000000, -0.205835, 0.978587]             # in-plane, ~lateral
    box_centre_mm: [0.137, -21.364, 20.668]       # centre of the box's top face (in the plane)
    half_extents_mm: [17.786, 17.195]     # along axis1, axis2
    thickness_mm: 10.0        # collision box depth below the plane (modelling choice)
    rms_mm: 1.494              # rms perpendicular distance of the fitted centroids
    posterior_slope_deg: 5.86   # atan(-n_x/n_y), + = plateau falls posteriorly
    n_faces: 3746
    fit_region: lateral_plateau

fit_regions:
  # Face-selection criteria (knee_drake.data.anatomy_fit.select_faces; all AND-ed). Units mm and deg.
  # sagittal_angle_deg: angle of the outward face normal's x-y projection, 0 = distal (-y),
  #   +90 = posterior (-x), -90 = anterior (+x); [-15, 105] = from 15 deg anterior of distal to
  #   15 deg above posterior (MISSION.md section 9: 'between 15 deg distal and 105 deg posterior').
  # side: medial = centroid z < 0, lateral = z > 0. min_abs_z_mm drops the notch / tibial spines;
  # max_x_mm drops the trochlea. The knee's behaviour is very sensitive to these (MISSION.md s. 9).
  medial_condyle:
    mesh: lenhart2015-R-femur-subchondral-bone.stl
    sagittal_angle_deg: [-15.0, 105.0]
    min_abs_z_mm: 6.000
    max_x_mm: 15.000
    side: medial
  lateral_condyle:
    mesh: lenhart2015-R-femur-subchondral-bone.stl
    sagittal_angle_deg: [-15.0, 105.0]
    min_abs_z_mm: 6.000
    max_x_mm: 15.000
    side: lateral
  medial_plateau:
    mesh: lenhart2015-R-tibia-cartilage.stl
    min_normal_y: 0.600
    min_abs_z_mm: 6.000
    side: medial
    margin_mm: 2.000
  lateral_plateau:
    mesh: lenhart2015-R-tibia-cartilage.stl
    min_normal_y: 0.600
    min_abs_z_mm: 6.000
    side: lateral
    margin_mm: 2.000

contact_law:
  # Thesis Eq. 3.3-3.6 (ADAMS IMPACT): Fn = k g + STEP(g, 0, 0, dmax, cmax) dg/dt,
  # k = 10000 N/mm, dmax = 1 mm, cmax = 100 N s/mm, frictionless.
  # Drake point contact: stiffness k = 1e4 N/mm = 1e7 N/m. SAP's linear dissipation model uses
  # a relaxation time tau with damping c = tau k, so tau = cmax / k = 100 / 10000 = 0.01 s.
  # (IMPACT ramps the damping in over the first dmax = 1 mm of penetration; Drake applies it fully
  # from first contact - a small difference at this model's penetrations: 200 N / 1e7 N/m = 0.02 mm.)
  stiffness_N_per_m: 1.0e+07
  relaxation_time_s: 0.01
  mu_static: 0.0
  mu_dynamic: 0.0
  dissipation_note: ADAMS IMPACT k=10000 N/mm and cmax=100 N s/mm mapped to Drake point contact stiffness 1e7 N/m and SAP relaxation time tau = cmax/k = 0.01 s

# Thesis reference point for translations (MISSION.md s. 3, s. 5): tibial attachment of pACL,
# here the mean of Lenhart ACLpl1-6 pN points (= ligaments.csv pACL tibia_*), tibia_proximal_r, mm.
reference_point_mm: [12.229, -21.390, 2.644]
# Tibia centre of mass in tibia_proximal_r, mm (from body.yaml: Lenhart .osim tibia_r COM + 6 mm x).
tibia_com_mm: [6.000, -173.133, 0.000]
