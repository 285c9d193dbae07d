# A 25 deg ramp across the whole arena up to a plateau (rise 0.47 m) that holds the light. One robot's
# motors give at most 1.5 N: they hold it on slopes up to asin(1.5 / (0.5 * 9.81)) = 17.8 deg, so it
# slides back down this one. See docs/simulation.md for the measurement. A hinged chain of 11-12 climbs it
# (docs/assembly.md, "Slopes"): `--robots 14`.
name: slope
seed: 3
arena: {width: 6.0, height: 3.0}
terrain:
  roughness: 0.003
  resolution: 48
  difficult_zones:
    - {kind: slope, center: [3.0, 1.5], width: 3.0, length: 1.0, angle_deg: 25.0, axis: x}
targets:
  - center: [5.0, 1.5]
    radius: 0.5
    light: {intensity: 1.0, d0: 1.5, height: 0.8}   # 0.33 m above the plateau; d0 1.5: read above light_threshold at the foot
robots:
  count: 6
  start: {center: [1.2, 1.5], radius: 0.6}
