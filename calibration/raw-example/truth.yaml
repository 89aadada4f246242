joint_stiffness_nmm_per_rad: 400.0
stiffness_scatter: 0.05
friction: 0.12
stretch_mm_per_n: 0.02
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
gravity_link_mass_g: 0.0
gravity_direction:
- 0.0
- -1.0
- 0.0
payload_n: 0.0
dead_band_mm: 0.0
backlash_mm: 0.0
stiffness_gradient: 0.0
link_length_error: 0.0
pretension_n: []
segment_stiffness: []
stretch_by_length: 0.0
marker_offset_mm:
- 0.0
- 0.0
- 0.0
tip_only: false
mocap_noise_mm: 0.3
bend_friction: 0.0
seed: 0
estimator_equivalent:
  model.friction: 0.12
  model.stretch_mm2: 8.0
  sensor.position:
  - 1.5
  - -1.0
  - 0.5
  sensor.rotation:
  - 1.0
  - -1.5
  - 12.0
  sensor.arc_offset: 2.0
  model.effects: {}
clocks:
  fbgs_clock_offset_s: 3.217
  fbgs_utc_offset_h: 1.0
  fbgs_rate_hz: 10.0
  mocap_clock_offset_s: -1.84
  mocap_utc_offset_h: -5.0
  mocap_rate_hz: 30.0
  hold_s: 1.2
  start_utc: '2026-12-16T10:00:00.000000Z'
