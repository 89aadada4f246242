# A tethered robot for helical rolling locomotion in a 21 mm (inner diameter) tube, after
# the paper's locomotion demo: 15 mm diameter, three helical tendons 120 deg apart, three
# servos. Short links (8 mm) let it curl into the steep helix a 21 mm tube leaves room for;
# `ujtool design routing` tunes the twist for a chosen helix pitch. Units: mm and degrees.
# `ujtool design parts` builds it: the joints are cut from a 10 x 1 mm tube, small pivots
# keep the joint module's relief (link faces 2.70 mm from each joint centre for a 20 deg
# stop) within the 8 mm links, and the printed 15 mm links carry the tendons outside the
# joint modules, where every crossing stays clear of the module up to the bend limit.
name: locomotion-helix
tube:
  outer_diameter: 10.0      # 10 x 1 mm stock tube for the joint modules
  inner_diameter: 8.0       # open centre (tether, wiring)
joint:
  bend_limit: 20.0          # a 70 deg helix in a 21 mm tube bends each joint ~18 deg
  half_gap: 2.75            # joint centre to each link face: the relief needs >= 2.70 mm
                            # (`design parts` says the minimum); 8 - 2 x 2.75 = 2.5 mm of
                            # link body
links:
  count: 20
  length: 8.0               # 160 mm in all
tendons:                    # three helices, 120 deg apart, same twist; radius within the
                            # range `design routing` searches (outside the joint modules,
                            # clear of them to the bend limit, inside the links' wall)
  - {name: t0, routing: helical, radius: 6.5, azimuth: 0.0, twist: 18.0}
  - {name: t1, routing: helical, radius: 6.5, azimuth: 120.0, twist: 18.0}
  - {name: t2, routing: helical, radius: 6.5, azimuth: 240.0, twist: 18.0}
model:
  friction: 0.0             # uncalibrated: `ujtool calibrate` fits it. Friction tapers the
                            # helix (tension falls at every way point of a twisted tendon):
                            # see the friction table of `ujtool design routing --report`
  stretch: 0.0
  effects: {}
manufacturing:              # joint module and links for `ujtool design parts`
  pivot_radius: 0.55        # 1.1 mm pivot lobes (the default 1.2 mm radius needs 3.31 mm
                            # faces: longer crossings, 1.4 mm of link body)
  pivot_clearance: 0.05
  socket_web: 0.45          # material beyond each socket (min_web 0.25; measured 0.51)
  neck_width: 0.7           # the neck slot leaves its socket 1.08 mm wide (at the bore),
                            # narrower than the 1.1 mm lobe, which snaps in and stays
  link_outer_diameter: 15.0 # printed links, wider than the 10 mm joint tube: the robot's
                            # diameter in the pipe. The tendons (radius 6.5 mm, beyond the
                            # tube's 5 mm) cross each joint outside the module: no
                            # tendon_passage key needed, `design parts` infers it
sensor:
  position: [0.0, 0.0, 0.0]
  rotation: [0.0, 0.0, 0.0]
  arc_offset: 0.0
actuators:
  port: /dev/ttyUSB0
  baudrate: 57600
  servos:                   # the 6.5 mm moment arm takes up ~23 mm at a 75 deg helix (a
                            # 70 deg one ~40 mm); 8.5 mm spools keep up with the 0.33 Hz
                            # helical roll at the 30 mm that presses the helix on the wall
                            # (62 mm/s peak of 65; `ujtool locomote`, docs/locomote.md) and
                            # still hold 81 N; 45 mm is 0.84 turn of them
    - {tendon: t0, id: 1, spool_radius: 8.5, direction: 1, max_displacement: 45.0}
    - {tendon: t1, id: 2, spool_radius: 8.5, direction: 1, max_displacement: 45.0}
    - {tendon: t2, id: 3, spool_radius: 8.5, direction: 1, max_displacement: 45.0}
