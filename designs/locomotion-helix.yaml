# A tethered robot for helical rolling locomotion in a 21 mm (inner diameter) tube, after
# the paper's locomotion demo: 15 mm diameter, three helical tendons 120 deg apart, three
# servos. Short links (8 mm) let it curl into the steep helix a 21 mm tube leaves room for;
# `ujtool design routing` tunes the twist for a chosen helix pitch. Units: mm and degrees.
# `ujtool design parts` builds it: small pivots keep the joint module's relief (link faces
# 3.55 mm from each joint centre for a 20 deg stop) within the 8 mm links, and the tendons
# cross each joint through the module's open centre (radius <= 4.05 mm).
name: locomotion-helix
tube:
  outer_diameter: 15.0
  inner_diameter: 9.0       # open centre: the tendons cross the joints here
joint:
  bend_limit: 20.0          # a 70 deg helix in a 21 mm tube bends each joint ~18 deg
  half_gap: 3.58            # joint centre to each link face: the relief needs >= 3.55 mm
                            # (`design parts` says the minimum); 8 - 2 x 3.58 = 0.84 mm of
                            # link body, at least 2 x manufacturing.min_wall
links:
  count: 20
  length: 8.0               # 160 mm in all
tendons:                    # three helices, 120 deg apart, same twist; radius within the
                            # range `design routing` searches (module bore, link walls)
  - {name: t0, routing: helical, radius: 3.9, azimuth: 0.0, twist: 18.0}
  - {name: t1, routing: helical, radius: 3.9, azimuth: 120.0, twist: 18.0}
  - {name: t2, routing: helical, radius: 3.9, azimuth: 240.0, twist: 18.0}
model:
  friction: 0.0             # uncalibrated: `ujtool calibrate` fits it. Friction tapers the
                            # helix (tension falls at every way point of a twisted tendon):
                            # see the friction table of `ujtool design routing --report`
  stretch: 0.0
  effects: {}
manufacturing:              # joint module and links for `ujtool design parts`
  pivot_radius: 0.55        # 1.1 mm pivot lobes (default 1.2 mm radius needs 4.68 mm faces)
  pivot_clearance: 0.05
  socket_web: 0.45          # material beyond each socket (min_web 0.25; measured 0.48)
  neck_width: 0.8           # the neck slot (0.97 mm at the socket) stays narrower than the
                            # 1.1 mm lobe, which therefore cannot slip out of its socket
  link_inner_diameter: 5.0  # bore of the printed links: a wall around the tendon channels,
                            # whose helical chords dip to rho cos(twist/2) mid-link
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
