# A collective decision between two target areas (docs/behaviours.md, examples/majority.py): A at (1, 2)
# with a light of intensity 1.0 (the better area), B at (3, 2) with 0.3; 12 robots start around the nest
# between them in an open, flat 4 x 4 m arena.
name: two_targets
seed: 0
arena: {width: 4.0, height: 4.0}
terrain:
  roughness: 0.0
  resolution: 16
  obstacles: []
  difficult_zones: []
targets:
  - center: [1.0, 2.0]
    radius: 0.4
    light: {intensity: 1.0, d0: 0.6, height: 0.3}
  - center: [3.0, 2.0]
    radius: 0.4
    light: {intensity: 0.3, d0: 0.6, height: 0.3}
robots:
  count: 12
  start: {center: [2.0, 2.0], radius: 0.8}
  min_spacing: 0.25
