# The paper's 170 mm prototype routed for fabrication: the same ten 17 mm links, 15 mm
# tube, one parallel and two helical tendons, with the geometry `ujtool design parts` can
# build: link faces far enough from the joint centre for the laser-cut joint module and a
# 25 deg bend, and tendons that cross each joint through the module's open centre.
# (designs/ujtdcr-170.yaml keeps the reference example's half_gap 1.5 mm and mid-wall tendons,
# which the model accepts but no joint module can realize.) Units: mm and degrees.
name: ujtdcr-170-fab
tube:                       # stock tube the joints are cut from
  outer_diameter: 15.0
  inner_diameter: 9.0       # open centre channel (tools, wiring, the FBG fibre)
joint:
  bend_limit: 25.0          # per axis; the joint's relief makes this a hard stop
  half_gap: 5.25            # joint centre to each link face: room for the joint module
                            # and a 25 deg bend (`design parts` says the minimum, 5.21)
links:
  count: 10
  length: 17.0              # joint centre to joint centre -> 170 mm backbone
tendons:
  # Tendons run in channels of the printed links and cross each joint through the joint
  # module's open centre (its laser-cut wall has no passage): radius <= 4.05 mm here.
  - name: p0                # parallel tendon on the +x side: bends toward +x
    routing: helical
    radius: 4.0
    azimuth: 0.0
    twist: 0.0              # twist 0 = parallel
  - name: h1                # helical: starts at 20 deg, a third of a turn over the robot
    routing: helical
    radius: 4.0
    azimuth: 20.0
    twist: 12.0             # deg of azimuth per link: 10 links x 12 = 120
  - name: h2                # its mirror image about the xz plane
    routing: helical
    radius: 4.0
    azimuth: 340.0
    twist: -12.0
model:
  friction: 0.0             # Capstan mu; `ujtool calibrate` fits it (the prototype needs it)
  stretch: 0.0              # tendon compliance, mm^2 (elongation = stretch x tension scale)
  effects: {}               # filled in by `ujtool diagnose`
manufacturing:              # laser and print constraints for `ujtool design parts`
  link_inner_diameter: 6.0  # bore of the printed links: the tendon channels sit around it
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
