# Aggregation (docs/behaviours.md): 12 robots start scattered over an open, flat 4 x 4 m arena.
name: scatter
seed: 0
arena: {width: 4.0, height: 4.0}
terrain:
  roughness: 0.0
  resolution: 16
  obstacles: []
  difficult_zones: []
targets:
  - center: [3.6, 3.6]
    radius: 0.25
    light: {intensity: 1.0, d0: 1.0, height: 0.3}
robots:
  count: 12
  start: {center: [2.0, 2.0], radius: 1.7}
  min_spacing: 0.5
