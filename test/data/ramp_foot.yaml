# The ramp integration test: slope_group.yaml's 20 deg ramp (one robot stops at its foot, a hinged chain of
# 8 climbs it), with the 10 robots started 0.4-1.2 m before the foot so that the search is short and the
# run is the assembly: the call at the foot, docking at the tail, the climb, letting go on the plateau.
name: ramp_foot
seed: 3
arena: {width: 6.0, height: 3.0}
terrain:
  roughness: 0.003
  resolution: 48
  difficult_zones:
    - {kind: slope, center: [3.0, 1.5], width: 3.0, length: 1.0, angle_deg: 20.0, axis: x}
targets:
  - center: [5.0, 1.5]
    radius: 0.5
    light: {intensity: 1.0, d0: 1.0, height: 0.7}
robots:
  count: 10
  start: {center: [1.7, 1.5], radius: 0.55}
