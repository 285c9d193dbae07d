# Two trenches like gap.yaml's, 2.5 m apart, between the start and the light: a chain crosses the first,
# disassembles, and the robots must meet and link up again at the second (docs/assembly.md). The second
# lip lies far enough beyond the first that its meeting point (1.4 m back) is on solid floor.
name: gap_two
seed: 2
arena: {width: 7.5, height: 3.0}
terrain:
  roughness: 0.003
  resolution: 60
  difficult_zones:
    - {kind: gap, center: [2.4, 1.5], width: 0.20, length: 3.0, depth: 0.12, axis: x}
    - {kind: gap, center: [4.9, 1.5], width: 0.20, length: 3.0, depth: 0.12, axis: x}
targets:
  - center: [6.6, 1.5]
    radius: 0.5
    light: {intensity: 1.0, d0: 1.0, height: 0.3}
robots:
  count: 6
  start: {center: [1.1, 1.5], radius: 0.6}
