# E1 with the ACL removed (aACL + pACL): the surgery hook of the scenario system.
name: passive_flexion_no_acl
description: "E1 passive flexion under gravity without the ACL (aACL + pACL removed)"
experiment: passive_flexion
knee:
  ligaments:
    condition: no_acl
passive_flexion:
  mode: gravity
  duration_s: 4.0
# 2 ms SAP steps: within 0.3° of a 0.1 ms reference and 2x faster than 1 ms; 4 ms diverges
# (benchmarks/speed_accuracy.md).
plant_config:
  time_step: 2.0e-3
