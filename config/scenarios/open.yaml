# The classic patterns (docs/behaviours.md): 12 robots start packed in the middle of an open, flat 6 x 6 m
# arena (dispersion, flocking, random walk). The target disc in a corner is there for the ordering factor.
name: open
seed: 0
arena: {width: 6.0, height: 6.0}
terrain:
  roughness: 0.0
  resolution: 24
  obstacles: []
  difficult_zones: []
targets:
  - center: [5.4, 5.4]
    radius: 0.3
    light: {intensity: 1.0, d0: 1.0, height: 0.3}
robots:
  count: 12
  start: {center: [3.0, 3.0], radius: 0.9}
  min_spacing: 0.25
