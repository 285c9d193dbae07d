# gap.yaml in a corridor half as wide (1.5 m): robots reach the trench close to a side wall, where a
# meeting point taken against an oblique heading lies outside the arena (docs/assembly.md).
name: gap_narrow
seed: 2
arena: {width: 6.0, height: 1.5}
terrain:
  roughness: 0.003
  resolution: 48
  difficult_zones:
    - {kind: gap, center: [3.0, 0.75], width: 0.20, length: 1.5, depth: 0.12, axis: x}
targets:
  - center: [5.0, 0.75]
    radius: 0.5
    light: {intensity: 1.0, d0: 1.0, height: 0.3}
robots:
  count: 6
  start: {center: [1.2, 0.75], radius: 0.55}
