robot: designs/tdcr-3seg.yaml
gravity:
- 0.0
- -1.0
- 0.0
notes: 'simulated by ujtool simulate (seed 5); tip.csv: a tracked marker on a stalk
  (marker_offset_mm from the tip, last link''s frame), tracker frame; true parameters
  in truth.yaml'
