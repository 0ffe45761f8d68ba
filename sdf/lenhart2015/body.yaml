# Inertial data of the spherical knee (model M1). Written by tools/derive_lenhart2015.py.
# SI units (kg, m, kg m^2). Inertias are about the COM, axes of the named Lenhart frame
# (+x anterior, +y superior, +z lateral).

tibia:
  frame: tibia_proximal_r
  mass_kg: 4.0
  mass_source: thesis (Akalan) section 3.1, shank mass 4 kg (MISSION.md s. 3)
  inertia_kg_m2: {ixx: 0.0672, iyy: 0.005334, izz: 0.0672, ixy: 0.0, ixz: 0.0, iyz: 0.0}
  inertia_source: thesis Ixx = Iyy = 0.0672, Izz = 0.005334 kg m^2 with z along the tibial long axis;
    the long axis is +y in tibia_proximal_r, so here Ixx = 0.0672, Iyy = 0.005334, Izz = 0.0672
  com_m: [0.006000, -0.173133, 0.000000]
  com_source: Lenhart .osim body tibia_r mass_center [0.000000, -0.173133, 0.000000] m plus the weld offset tibia_r in tibia_proximal_r [0.006000, 0.000000, 0.000000] m (joint tibia_tibia_proximal_r, no rotation)
  lenhart_mass_kg: 2.652068   # .osim tibia_r mass, for reference (not used)
  lenhart_inertia_kg_m2: [0.024905, 0.004281, 0.025928]  # .osim tibia_r [Ixx Iyy Izz], not used

femur:
  frame: femur_distal_r
  mass_kg: 10.0
  mass_source: nominal - the femur is welded to the world in every knee-only experiment
  inertia_kg_m2: {ixx: 0.12, iyy: 0.025, izz: 0.12, ixy: 0.0, ixz: 0.0, iyz: 0.0}
  inertia_source: nominal, rounded from Lenhart .osim femur_r inertia [0.1202, 0.0247, 0.1202]
  com_m: [0.0, 0.0, 0.0]
  com_source: nominal (welded)

patella:
  frame: patella_r
  mass_kg: 0.1
  mass_source: thesis section 3.3 (after Caruntu & Hefzy 2004), m = 0.1 kg
  inertia_kg_m2: {ixx: 1.5625e-06, iyy: 3.125e-05, izz: 1.615625e-05, ixy: 0.0, ixz: 0.0, iyz: 0.0}
  inertia_source: thesis section 3.3 (Ixx = 1.5625e-6, Iyy = 3.125e-5, Izz = 1.615625e-5 kg m^2);
    the thesis does not state its patella axes - taken as given in patella_r
  lenhart_mass_kg: 0.398116   # .osim patella_r mass (alternative)
  lenhart_inertia_kg_m2: [0.000013066, 0.000060432, 0.000060432]  # .osim patella_r [Ixx Iyy Izz] about its COM
  lenhart_com_m: [0.000000, 0.000000, 0.000000]
  lenhart_source: lenhart2015.osim body patella_r
