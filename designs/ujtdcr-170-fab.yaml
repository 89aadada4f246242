# The paper's 170 mm prototype routed for fabrication: the same ten 17 mm links, one parallel
# and two helical tendons, with the geometry `ujtool design parts` can build. The joints are
# cut from a stock 10 x 1 mm stainless tube; the printed links are 16 mm guide discs that
# carry the tendons outside the joint modules. Between two link faces each tendon crosses the
# joint in free space beside the module: at 7.15 mm from the axis it clears the module at
# every pose up to the 25 deg bend limit (both axes at once), with 1.8x the moment arm a
# tendon through the module's open centre could have (4 mm at most in a 15 mm tube, where it
# touched the module's bore past 1.25 deg). A 16 mm robot like the paper's 15 mm one.
# (designs/ujtdcr-170.yaml keeps the reference example's half_gap 1.5 mm and mid-wall tendons,
# which the model accepts but no joint module can realize.) Units: mm and degrees.
name: ujtdcr-170-fab
tube:                       # stock tube the joints are cut from: 10 x 1 mm
  outer_diameter: 10.0
  inner_diameter: 8.0       # open centre channel (tools, wiring, the FBG fibre)
joint:
  bend_limit: 25.0          # per axis; the joint's relief makes this a hard stop
  half_gap: 4.2             # joint centre to each link face: room for the joint module
                            # and a 25 deg bend (`design parts` says the minimum, 4.16)
links:
  count: 10
  length: 17.0              # joint centre to joint centre -> 170 mm backbone
tendons:
  # Tendons run in channels of the 16 mm printed links and cross each joint outside the
  # joint module (manufacturing.tendon_passage: outside). Crossings at 7.13 mm or more stay
  # clear of the module up to the bend limit; the links' outer wall allows up to 7.2 mm.
  - name: p0                # parallel tendon on the +x side: bends toward +x
    routing: helical
    radius: 7.15
    azimuth: 0.0
    twist: 0.0              # twist 0 = parallel
  - name: h1                # helical: starts at 20 deg, a third of a turn over the robot
    routing: helical
    radius: 7.15
    azimuth: 20.0
    twist: 12.0             # deg of azimuth per link: 10 links x 12 = 120
  - name: h2                # its mirror image about the xz plane
    routing: helical
    radius: 7.15
    azimuth: 340.0
    twist: -12.0
model:
  friction: 0.0             # Capstan mu; `ujtool calibrate` fits it (the prototype needs it)
  stretch: 0.0              # tendon compliance, mm^2 (elongation = stretch x tension scale)
  effects: {}               # filled in by `ujtool diagnose`
manufacturing:              # laser and print constraints for `ujtool design parts`
  neck_width: 1.6           # the neck slot leaves its socket 2.35 mm wide (at the bore),
                            # narrower than the 2.4 mm lobe, which snaps in and stays
  link_outer_diameter: 16.0 # printed tendon guide discs, wider than the 10 mm joint tube
  tendon_passage: outside   # tendons cross each joint outside the module (the default
                            # would infer it from the radii: every crossing beyond 5 mm)
sensor:                     # FBG registration, fitted by `ujtool calibrate`
  position: [0.0, 0.0, 0.0]
  rotation: [0.0, 0.0, 0.0]
  arc_offset: 0.0
actuators:                  # Dynamixel XC330-T288-T, Protocol 2.0, one per tendon
  port: /dev/ttyUSB0
  baudrate: 57600
  servos:
    - {tendon: p0, id: 1, spool_radius: 5.0, direction: 1}
    - {tendon: h1, id: 2, spool_radius: 5.0, direction: 1}
    - {tendon: h2, id: 3, spool_radius: 5.0, direction: 1}
