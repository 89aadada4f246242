# The paper's 170 mm prototype (Shentu and Burgner-Kahrs): ten 17 mm links joined by
# universal joints laser-cut from a 15 mm tube, one parallel and two helical tendons.
# Copy this file to start a design of your own; every key is explained in
# docs/description.md. Units: mm and degrees.
name: ujtdcr-170
tube:                       # stock tube the joints are cut from
  outer_diameter: 15.0
  inner_diameter: 9.0       # open centre channel (tools, wiring, the FBG fibre)
joint:
  bend_limit: 25.0          # per axis; the joint's relief makes this a hard stop
  half_gap: 1.5             # joint centre to the face of each neighbouring link
links:
  count: 10
  length: 17.0              # joint centre to joint centre -> 170 mm backbone
tendons:
  - name: p0                # parallel tendon on the +x side: bends toward +x
    routing: helical
    radius: 6.0             # mid-wall of the 15/9 mm tube
    azimuth: 0.0
    twist: 0.0              # twist 0 = parallel
  - name: h1                # helical: starts at +y, one full turn clockwise seen from the tip
    routing: helical
    radius: 6.0
    azimuth: 90.0
    twist: 36.0             # deg of azimuth per link: 10 links x 36 = 360
  - name: h2                # its mirror image: pulled together with h1 the bends add up
    routing: helical
    radius: 6.0
    azimuth: 270.0
    twist: -36.0
model:
  friction: 0.0             # Capstan mu; `ujtool calibrate` fits it (the prototype needs it)
  stretch: 0.0              # tendon compliance, mm^2 (elongation = stretch x tension scale)
  effects: {}               # filled in by `ujtool diagnose`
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
