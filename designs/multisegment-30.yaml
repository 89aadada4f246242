# An ordinary three-segment TDCR discretized as a chain: 30 joints, 9 parallel tendons,
# three per segment at 120 deg, ending at links 10, 20 and 30 (`end_link`). The same model
# serves it; the benchmark uses it for the large-size figures. Units: mm and degrees.
name: multisegment-30
tube:
  outer_diameter: 12.0
  inner_diameter: 6.0
joint:
  bend_limit: 15.0
  half_gap: 1.0
links:
  count: 30
  length: 10.0
tendons:
  - {name: s1a, routing: helical, radius: 4.5, azimuth: 0.0, end_link: 10}
  - {name: s1b, routing: helical, radius: 4.5, azimuth: 120.0, end_link: 10}
  - {name: s1c, routing: helical, radius: 4.5, azimuth: 240.0, end_link: 10}
  - {name: s2a, routing: helical, radius: 4.5, azimuth: 40.0, end_link: 20}
  - {name: s2b, routing: helical, radius: 4.5, azimuth: 160.0, end_link: 20}
  - {name: s2c, routing: helical, radius: 4.5, azimuth: 280.0, end_link: 20}
  - {name: s3a, routing: helical, radius: 4.5, azimuth: 80.0, end_link: 30}
  - {name: s3b, routing: helical, radius: 4.5, azimuth: 200.0, end_link: 30}
  - {name: s3c, routing: helical, radius: 4.5, azimuth: 320.0, end_link: 30}
