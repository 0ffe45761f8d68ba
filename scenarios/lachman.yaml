# Lachman test, KT-1000 style: at 25° flexion, anterior load 0 -> +134 N, hold, then through 0 to
# -134 N (posterior), hold: the load-displacement curve and the total anterior-posterior laxity.
# (134 N = 30 lbf, the KT-1000 arthrometer's top force.)
name: lachman
description: "Lachman / KT-1000 at 25°: +-134 N load-displacement, intact vs no ACL"
experiment: drawer
knee:
  anatomy: lenhart2015
  articular: spherical
drawer:
  flexion_deg: [25.0]
  load_N: 134.0
  direction: anterior
  bidirectional: true
  conditions: [intact, no_acl]
  ramp_s: 0.67
  hold_s: 1.0
  settle_s: 1.0
output:
  sample_period_s: 0.01
