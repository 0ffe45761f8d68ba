# Plant configuration each articular variant of sdf/lenhart2015/knee_<variant>.sdf needs.
# Written by tools/make_articular_meshes.py. All variants: discrete SAP at 1 ms and
# adjacent_bodies_collision_filters: false (the default true silently removes femur-tibia contact).
spherical:
  sdf: knee_spherical.sdf
  contact_model: point
  discrete_contact_approximation: sap
  adjacent_bodies_collision_filters: false
constraint_based:
  sdf: knee_constraint_based.sdf
  contact_model: point
  discrete_contact_approximation: sap
  adjacent_bodies_collision_filters: false
mesh:
  sdf: knee_mesh.sdf
  contact_model: hydroelastic_with_fallback
  discrete_contact_approximation: sap
  adjacent_bodies_collision_filters: false
cartilage:  # knee_mesh.sdf with the Lenhart femoral cartilage (tools/make_cartilage_meshes.py)
  sdf: knee_cartilage.sdf
  contact_model: hydroelastic_with_fallback
  discrete_contact_approximation: sap
  adjacent_bodies_collision_filters: false
