# The steepest ramp measured that a linked group climbs and one robot cannot: 19 deg, 1.0 m long (rise
# 0.33 m). One robot needs m g sin 19 = 1.60 N and has 1.5 N, so it stops at the foot; 10 robots hinged
# in a line climb it (8 do not), 25 deg (slope.yaml) none of 4-10 (docs/assembly.md, "Slopes").
name: slope_group
seed: 3
arena: {width: 6.0, height: 3.0}
terrain:
  roughness: 0.003
  resolution: 48
  difficult_zones:
    - {kind: slope, center: [3.0, 1.5], width: 3.0, length: 1.0, angle_deg: 19.0, axis: x}
targets:
  - center: [5.0, 1.5]
    radius: 0.5
    light: {intensity: 1.0, d0: 1.0, height: 0.7}   # absolute height: 0.34 m above the plateau
robots:
  count: 10
  start: {center: [1.2, 1.5], radius: 0.7}
