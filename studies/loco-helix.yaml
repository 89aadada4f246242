# A design study of the rolling robot: the tendons' twist and the link count. For each
# variant the helix it bends into in the 21 mm pipe (pitch, turns, the pull that forms it)
# and whether its parts can be made.
#   ujtool sweep studies/loco-helix.yaml --out loco-helix.parquet \
#       --plot loco-helix.png --pareto helix.turns,-helix.lead_mm
base: ../designs/locomotion-helix.yaml
vary:
  tendons.*.twist: {range: [20, 44, 7]}     # deg per link: 20, 24, ... 44 (one for all)
  links.count: [16, 20, 24]
measure: [helix, buildable]
helix: {tube: 21}
