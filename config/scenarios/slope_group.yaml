# A ramp one robot cannot climb and a hinged chain of 8 can: 20 deg, 1.0 m long (rise 0.36 m). One robot
# needs m g sin 20 = 1.68 N and has 1.5 N, so it stops at the foot; 6.5 bodies fit on the ramp, so a chain
# needs 8 with every wheel loaded (7 stop), and 8 climb on every terrain seed. slope.yaml's 25 deg needs 12
# (docs/assembly.md, "Slopes"). 10 robots: the chain of 8 and two to spare.
name: slope_group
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
    light: {intensity: 1.0, d0: 1.5, height: 0.7}   # 0.34 m above the plateau (rise 0.36 m); d0 1.5: read above light_threshold from x 1.6 on, the foot included
robots:
  count: 10
  start: {center: [1.2, 1.5], radius: 0.7}
