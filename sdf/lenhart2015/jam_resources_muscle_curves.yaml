# Per-muscle passive fibre curve of lenhart2015.osim as published in opensim-jam-org/jam-resources
# (models/knee_healthy/lenhart2015/lenhart2015.osim, commit bc766721ea26e9b04ff7bb942768aaacbd8b28cc;
# Apache-2.0, the licence of the Lenhart data here, see LICENSE). That copy is the model JAM's
# passive-flexion example (matlab/example/PassiveKneeFlexion/healthy/examplePassiveFlexion.m, same
# commit) runs, i.e. the one behind the plots our jam_pf_* targets are read from. It differs from the
# shared lenhart2015.osim (which right_leg_muscles.yaml is derived from) in exactly these muscle
# properties: each muscle below has <FiberForceLengthCurve><strain_at_one_norm_force>2</...>
# (OpenSim's default, kept by every other muscle and by the shared file: 0.7). Numbers copied
# verbatim from that file (read with a parser, 2026-12-21); nothing else of it is used here.
# The same seven values are in ../shared/data/smith2019/smith2019.osim (jam-resources' Smith 2019 knee =
# this knee + menisci, the model of JAM's healthy_meniscus anterior-laxity example), checked 2026-12-21.
# Other differences of that copy, not applied (docs/jam_protocols.md 2e): cartilage elastic modulus
# 5 MPa with variable thickness and the non-lumped nonlinear elastic foundation (shared file: 10 MPa,
# uniform, lumped linear); SpringGeneralizedForce viscosities (damping only).
source: opensim-jam-org/jam-resources@bc766721ea26e9b04ff7bb942768aaacbd8b28cc:models/knee_healthy/lenhart2015/lenhart2015.osim
passive_strain_at_one_norm_force:
  gaslat_r: 2.0
  gasmed_r: 2.0
  recfem_r: 2.0
  soleus_r: 2.0
  vasint_r: 2.0
  vaslat_r: 2.0
  vasmed_r: 2.0
