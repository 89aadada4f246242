# A small three-segment robot for the multi-segment diagnosis tests: 3 segments x 4 links
# (the same length and tendon layout as designs/tdcr-3seg.yaml, coarser), so that a whole
# diagnosis runs in seconds rather than minutes.
name: tdcr-3x4
tube:
  outer_diameter: 11.0
  inner_diameter: 5.0
joint:
  bend_limit: 30.0
  half_gap: 0.8
links:
  count: 12
  length: 15.5
tendons:
  - {name: s1a, routing: helical, radius: 4.0, azimuth: 0.0, end_link: 4}
  - {name: s1b, routing: helical, radius: 4.0, azimuth: 120.0, end_link: 4}
  - {name: s1c, routing: helical, radius: 4.0, azimuth: 240.0, end_link: 4}
  - {name: s2a, routing: helical, radius: 4.0, azimuth: 40.0, end_link: 8}
  - {name: s2b, routing: helical, radius: 4.0, azimuth: 160.0, end_link: 8}
  - {name: s2c, routing: helical, radius: 4.0, azimuth: 280.0, end_link: 8}
  - {name: s3a, routing: helical, radius: 4.0, azimuth: 80.0, end_link: 12}
  - {name: s3b, routing: helical, radius: 4.0, azimuth: 200.0, end_link: 12}
  - {name: s3c, routing: helical, radius: 4.0, azimuth: 320.0, end_link: 12}
