# Patellofemoral (M3) data of the Lenhart 2015 knee. Written by tools/derive_patellofemoral.py
# (edit the script, not this file). Frames: femur_distal_r, tibia_proximal_r, patella_r (Lenhart),
# +x anterior, +y superior, +z lateral; mm unless the key says otherwise.
source: "Lenhart et al. 2015 (OpenSim-JAM, Apache-2.0) geometry and attachments; thesis (Akalan \xA73.3, after Caruntu\
  \ & Hefzy 2004) mass, inertia, tendon stiffness; tools/derive_patellofemoral.py"
patella:
  sdf: patella.sdf
  placement_in_femur_mm:
  - 53.0
  - 5.0
  - 4.0
  placement_source: lenhart2015.osim CustomJoint pf_r default values pf_tx/ty/tz_r = 0.053/0.005/0.004 m, rotations
    0 (the MRI pose); the femur->patella joint's zero
  mass_kg: 0.1
  inertia_kg_m2:
    ixx: 3.125e-05
    iyy: 1.524469e-05
    izz: 1.615625e-05
  inertia_axes: 'patella_r: x antero-posterior (plate normal), y superior-inferior (long axis), z medial-lateral'
  inertia_source: thesis Ixx 1.5625e-6, Iyy 3.125e-5, Izz 1.615625e-5 kg m^2 (axes not stated) violate the triangle
    inequality; kept the largest (about the plate normal, x) and the middle (about z); the smallest raised to 1.01*(Iyy
    - Izz) about the long axis (y)
  collision:
    geometry: patellofemoral_patella_cartilage
    file: patella_cartilage.vtk
    vertices: 1053
    tets: 4667
    H_mm: 1.5491
    hydroelastic_modulus_Pa: 9792937.0
    thickness_mm: 3.0
    derivation: patella_cartilage.obj closed into a 3 mm layer (Lenhart Smith2018ContactMesh patella_cartilage thickness),
      TetGen, Drake RefineVolumeMesh; E_h = K H with the Lenhart lumped foundation K (E 10 MPa, nu 0.45, 3 + 3 mm)
trochlea:
  mesh: meshes/patellofemoral_trochlea.obj
  mesh_faces: 1499
  mesh_from: meshes/femur_trochlea.obj + meshes/femur_articular.obj (x > 0)
  geometry: patellofemoral_trochlea
  contact: rigid hydroelastic (the femoral articular layer of tools/make_articular_meshes.py, x > 15 mm)
  wrap_cylinder:
    centre_mm:
    - 13.567
    - 10.1632
    radius_mm: 24.0417
    fit_rms_mm: 0.3357
    derivation: circle (sagittal x-y plane) fitted to the sulcus points of femur_trochlea.obj; the cylinder axis
      is the femoral medial-lateral (z) axis
  groove:
  - theta_deg: 0.0
    x_mm: 37.11
    y_mm: 11.205
    z_mm: 4.5
    sulcus_angle_deg: 156.0
    depth_mm: 1.891
  - theta_deg: -5.0
    x_mm: 37.618
    y_mm: 9.003
    z_mm: 3.5
    sulcus_angle_deg: 152.18
    depth_mm: 3.047
  - theta_deg: -10.0
    x_mm: 37.807
    y_mm: 6.734
    z_mm: 3.5
    sulcus_angle_deg: 146.28
    depth_mm: 4.194
  - theta_deg: -15.0
    x_mm: 37.425
    y_mm: 4.513
    z_mm: 3.5
    sulcus_angle_deg: 143.2
    depth_mm: 5.458
  - theta_deg: -20.0
    x_mm: 36.721
    y_mm: 2.371
    z_mm: 3.5
    sulcus_angle_deg: 137.06
    depth_mm: 6.316
  - theta_deg: -25.0
    x_mm: 35.643
    y_mm: 0.389
    z_mm: 3.5
    sulcus_angle_deg: 133.46
    depth_mm: 7.192
  - theta_deg: -30.0
    x_mm: 34.333
    y_mm: -1.43
    z_mm: 3.5
    sulcus_angle_deg: 130.67
    depth_mm: 7.684
  - theta_deg: -35.0
    x_mm: 32.964
    y_mm: -3.16
    z_mm: 3.5
    sulcus_angle_deg: 128.43
    depth_mm: 7.951
  - theta_deg: -40.0
    x_mm: 31.652
    y_mm: -4.909
    z_mm: 3.5
    sulcus_angle_deg: 129.22
    depth_mm: 7.948
  - theta_deg: -45.0
    x_mm: 30.265
    y_mm: -6.612
    z_mm: 3.5
    sulcus_angle_deg: 133.13
    depth_mm: 7.697
  - theta_deg: -50.0
    x_mm: 28.78
    y_mm: -8.259
    z_mm: 3.5
    sulcus_angle_deg: 134.5
    depth_mm: 7.276
  - theta_deg: -55.0
    x_mm: 27.147
    y_mm: -9.788
    z_mm: 3.5
    sulcus_angle_deg: 137.13
    depth_mm: 7.07
  - theta_deg: -60.0
    x_mm: 25.307
    y_mm: -11.067
    z_mm: 2.5
    sulcus_angle_deg: 140.99
    depth_mm: 6.901
  - theta_deg: -65.0
    x_mm: 23.33
    y_mm: -12.131
    z_mm: 2.5
    sulcus_angle_deg: 141.83
    depth_mm: 6.709
  - theta_deg: -70.0
    x_mm: 21.248
    y_mm: -12.973
    z_mm: 2.5
    sulcus_angle_deg: 145.8
    depth_mm: 6.585
  - theta_deg: -75.0
    x_mm: 19.04
    y_mm: -13.397
    z_mm: 1.5
    sulcus_angle_deg: 145.26
    depth_mm: 6.693
  - theta_deg: -80.0
    x_mm: 16.779
    y_mm: -13.355
    z_mm: 2.5
    sulcus_angle_deg: 142.84
    depth_mm: 7.129
patellar_tendon:
  stiffness_N_per_mm: 200.0
  law: F = kp (L - L0p) for L > L0p, else 0 (per element); plus damping c dL/dt while taut
  damping_N_s_per_m: 30.0
  elements:
  - name: PT_medial
    patella_mm:
    - 4.639
    - -12.102
    - -7.8575
    tibia_mm:
    - 34.8
    - -49.081
    - 7.323
    fibres:
    - PT2
    - PT6
  - name: PT_central
    patella_mm:
    - 4.498
    - -12.578
    - 3.3205
    tibia_mm:
    - 35.8745
    - -48.1095
    - 13.7925
    fibres:
    - PT4
    - PT3
  - name: PT_lateral
    patella_mm:
    - 2.828
    - -11.0345
    - 12.656
    tibia_mm:
    - 33.9505
    - -47.363
    - 18.9435
    fibres:
    - PT5
    - PT1
  derivation: Lenhart PT1-PT6 sorted medial->lateral by tibial z and paired into thirds (Hirokawa's trisection);
    each element joins the pair's mean patella and tibia points
  slack:
    scale: 0.802161
    target_ratio: 0.6
    achieved_ratio: 0.6
    slack_lengths_mm:
    - 39.37
    - 37.214
    - 37.555
    mean_slack_mm: 38.047
    at_flexion_deg: 89.8
    patellar_flexion_deg: 70.336
    quadriceps_N: 249.999
    method: scipy.optimize.brentq over the PT slack scale s (L0_i = s L_ref_i); each evaluation settles the knee
      at the initial flexion (rig holding flexion, quadriceps pre-load) and takes sum(PT tensions)/Q
    evaluations:
    - scale: 0.75
      ratio: 0.637659
      pt_force_N: 159.414247
      quadriceps_N: 249.999184
      patellar_flexion_deg: 71.244729
    - scale: 1.0
      ratio: 0.47995
      pt_force_N: 119.987045
      quadriceps_N: 249.999184
      patellar_flexion_deg: 65.029732
    - scale: 0.75
      ratio: 0.637659
      pt_force_N: 159.414247
      quadriceps_N: 249.999184
      patellar_flexion_deg: 71.244729
    - scale: 1.0
      ratio: 0.47995
      pt_force_N: 119.987045
      quadriceps_N: 249.999184
      patellar_flexion_deg: 65.029732
    - scale: 0.809697
      ratio: 0.592782
      pt_force_N: 148.194915
      quadriceps_N: 249.999184
      patellar_flexion_deg: 70.164064
    - scale: 0.800095
      ratio: 0.60177
      pt_force_N: 150.441896
      quadriceps_N: 249.999184
      patellar_flexion_deg: 70.37576
    - scale: 0.801985
      ratio: 0.600153
      pt_force_N: 150.037884
      quadriceps_N: 249.999184
      patellar_flexion_deg: 70.339165
    - scale: 0.802161
      ratio: 0.599999
      pt_force_N: 149.99916
      quadriceps_N: 249.999184
      patellar_flexion_deg: 70.335601
quadriceps_tendon:
  stiffness_N_per_mm: 200.0
  elements:
  - name: QT_medial
    patella_mm:
    - -0.3944
    - 15.6828
    - -9.3351
    source:
    - vasmed_r-P3
  - name: QT_central
    patella_mm:
    - -1.9534
    - 16.5153
    - 0.3904
    source:
    - recfem_r-P2
    - vasint_r-P3
  - name: QT_lateral
    patella_mm:
    - 1.6546
    - 15.0908
    - 11.85
    source:
    - vaslat_r-P3
  model: 3 tension-only springs from the patella's superior pole to a massless cross-bar that the quadriceps force
    pulls parallel to the femur (+y femur); the bar position solves sum(element tensions) = quadriceps force; each
    element wraps the wrap cylinder when the straight path would cut it
  derivation: 'Lenhart quadriceps insertions on patella_r: medial = vasmed_r-P3, central = mean of recfem_r-P2 and
    vasint_r-P3, lateral = vaslat_r-P3'
initial_guess:
  patellar_flexion_deg: 70.336
  patellar_rotation_deg: -2.023
  patellar_tilt_deg: 2.628
  translation_mm:
  - -52.78
  - -32.726
  - 0.219
  note: settled patella at the exercise's initial flexion with the solved PT slack (the placement rolls it along
    the groove from here)
