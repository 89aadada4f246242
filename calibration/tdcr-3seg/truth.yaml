joint_stiffness_nmm_per_rad: 500.0
stiffness_scatter: 0.05
friction: 0.12
stretch_mm_per_n: 0.15
sensor_position_mm:
- 1.5
- -1.0
- 0.5
sensor_rotation_deg:
- 1.0
- -1.5
- 12.0
arc_offset_mm: 2.0
noise_mm: 0.05
noise_growth: 0.0015
fbg_spacing_mm: 2.0
gravity_link_mass_g: 1.0
gravity_direction:
- 0.0
- -1.0
- 0.0
payload_n: 0.0
dead_band_mm: 0.0
backlash_mm: 0.0
stiffness_gradient: 0.0
link_length_error: 0.0
pretension_n:
- 1.0
segment_stiffness:
- 1.0
- 0.7
- 0.5
stretch_by_length: 0.5
marker_offset_mm:
- 3.0
- 0.0
- 12.0
tip_only: true
mocap_noise_mm: 0.3
bend_friction: 0.0
seed: 5
estimator_equivalent:
  model.friction: 0.12
  model.stretch_mm2: 50.0
  sensor.position:
  - 1.5
  - -1.0
  - 0.5
  sensor.rotation:
  - 1.0
  - -1.5
  - 12.0
  sensor.arc_offset: 2.0
  model.effects:
    gravity:
      wx: 0.0
      wy: -1.962e-05
      wz: 0.0
    segment_stretch:
      seg2: 12.5
      seg3: 25.0
    pretension:
      seg1: 0.1
      seg2: 0.125
      seg3: 0.15
    segment_stiffness:
      seg2: -0.3
      seg3: -0.5
    tip_marker:
      x: 3.0
      y: 0.0
      z: 12.0
