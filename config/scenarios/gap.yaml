# A trench across the whole arena between the start and the light. It is 0.20 m wide: wider than one
# body (0.16 m diameter), so a lone robot drops in and cannot climb its 0.12 m walls (body 0.06 m
# tall); a chain of 3+ linked robots (0.48 m) bridges it. See docs/simulation.md for the measurement.
name: gap
seed: 2
arena: {width: 6.0, height: 3.0}
terrain:
  roughness: 0.003
  resolution: 48
  difficult_zones:
    - {kind: gap, center: [3.0, 1.5], width: 0.20, length: 3.0, depth: 0.12, axis: x}
targets:
  - center: [5.0, 1.5]
    radius: 0.5
    light: {intensity: 1.0, d0: 1.0, height: 0.3}
robots:
  count: 6
  start: {center: [1.2, 1.5], radius: 0.6}
