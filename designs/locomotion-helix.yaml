# A tethered robot for helical rolling locomotion in a 21 mm (inner diameter) tube, after
# the paper's locomotion demo: 15 mm diameter, three helical tendons 120 deg apart, three
# servos. Short links (8 mm) let it curl into the steep helix a 21 mm tube leaves room for;
# `ujtool design routing` tunes the twist for a chosen helix pitch. Units: mm and degrees.
name: locomotion-helix
tube:
  outer_diameter: 15.0
  inner_diameter: 9.0
joint:
  bend_limit: 20.0
  half_gap: 1.2
links:
  count: 20
  length: 8.0               # 160 mm in all
tendons:                    # three helices, 120 deg apart, same twist
  - {name: t0, routing: helical, radius: 6.0, azimuth: 0.0, twist: 18.0}
  - {name: t1, routing: helical, radius: 6.0, azimuth: 120.0, twist: 18.0}
  - {name: t2, routing: helical, radius: 6.0, azimuth: 240.0, twist: 18.0}
model:
  friction: 0.0             # uncalibrated: `ujtool calibrate` fits it. Friction tapers the
                            # helix (tension falls at every way point of a twisted tendon):
                            # see the friction table of `ujtool design routing --report`
  stretch: 0.0
  effects: {}
sensor:
  position: [0.0, 0.0, 0.0]
  rotation: [0.0, 0.0, 0.0]
  arc_offset: 0.0
actuators:
  port: /dev/ttyUSB0
  baudrate: 57600
  servos:
    - {tendon: t0, id: 1, spool_radius: 5.0, direction: 1}
    - {tendon: t1, id: 2, spool_radius: 5.0, direction: 1}
    - {tendon: t2, id: 3, spool_radius: 5.0, direction: 1}
