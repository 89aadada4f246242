# Which variant of the rolling robot climbs best? For each tendon twist and link count, the
# helical-roll gait simulated in the 21 mm rubber tube (`ujtool locomote`'s model, MuJoCo)
# at 1.28 times the pull whose helix just touches the bore: the advance per cycle, slip,
# wall force, tendon tension and whether the servos can do it.
#   ujtool sweep studies/loco-climb.yaml --out loco-climb.parquet
base: ../designs/locomotion-helix.yaml
vary:
  tendons.*.twist: [36, 42]     # deg per link (the 75 deg helix is routed at 39.5)
  links.count: [18, 20]
measure: [helix, locomotion]
helix: {tube: 21}
locomotion: {tube: 21, wall_friction: 0.8, frequency: 0.33, cycles: 1}
