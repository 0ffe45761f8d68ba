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
