# A tolerance study of the fab robot: every tendon's channel radius off by a normal error
# (each tendon its own draw), at three tolerances; how far the tip lands from where the
# nominal robot puts it for two commands.
#   ujtool sweep studies/fab-tolerance.yaml --out fab-tolerance.parquet
base: ../designs/ujtdcr-170-fab.yaml
vary:
  tendons.*.radius: {normal: [7.15, [0.02, 0.05, 0.1]]}   # mm: mean, std (3 tolerances)
  joint.half_gap: {uniform: [4.15, 4.25]}                   # mm: the laser's +-0.05
samples: 50
seed: 1
measure: [tip_spread]
tip_spread:
  commands:
    - {p0: 3.0}
    - {h1: 2.0, h2: 2.0}
  quantile: 0.95
