# A design study of the fab robot: link count and bend limit on a grid. What each variant
# reaches, and whether its parts can be cut and printed.
#   ujtool sweep studies/fab-links.yaml --out fab-links.parquet --plot fab-links.png
base: ../designs/ujtdcr-170-fab.yaml
vary:
  links.count: [8, 10, 12]
  joint.bend_limit: {range: [15, 30, 4]}     # 15, 20, 25, 30 deg
measure: [workspace, buildable]
workspace: {samples: 300}
