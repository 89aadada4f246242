# A three-segment tendon-driven continuum robot of the size real labs build and record:
# 30 short links (186 mm), three parallel tendons per segment at 120 deg, each segment's
# tendons ending at its last link (10, 20, 30), the segments' tendons turned 40 deg apart.
# Real robots of this kind are pretensioned, stiffer in the base segment, and tracked by a
# motion-capture marker on a short stalk at the tip; calibration/tdcr-3seg/ holds a
# simulated recording of it (docs/diagnose.md). Units: mm and degrees.
name: tdcr-3seg
tube:
  outer_diameter: 11.0
  inner_diameter: 5.0
joint:
  bend_limit: 20.0
  half_gap: 0.8
links:
  count: 30
  length: 6.2
tendons:
  - {name: s1a, routing: helical, radius: 4.0, azimuth: 0.0, end_link: 10}
  - {name: s1b, routing: helical, radius: 4.0, azimuth: 120.0, end_link: 10}
  - {name: s1c, routing: helical, radius: 4.0, azimuth: 240.0, end_link: 10}
  - {name: s2a, routing: helical, radius: 4.0, azimuth: 40.0, end_link: 20}
  - {name: s2b, routing: helical, radius: 4.0, azimuth: 160.0, end_link: 20}
  - {name: s2c, routing: helical, radius: 4.0, azimuth: 280.0, end_link: 20}
  - {name: s3a, routing: helical, radius: 4.0, azimuth: 80.0, end_link: 30}
  - {name: s3b, routing: helical, radius: 4.0, azimuth: 200.0, end_link: 30}
  - {name: s3c, routing: helical, radius: 4.0, azimuth: 320.0, end_link: 30}
