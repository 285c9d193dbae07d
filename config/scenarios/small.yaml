# Small and fast (tests, smoke runs): 6 robots in a 4 x 4 m arena, one target, one obstacle.
name: small
seed: 1
arena: {width: 4.0, height: 4.0}
terrain:
  roughness: 0.003
  resolution: 32
  obstacles:
    - {shape: box, center: [0.9, 2.9], size: [0.4, 0.4], height: 0.2}
targets:
  - center: [3.2, 3.2]
    radius: 0.4
    light: {intensity: 1.0, d0: 1.0, height: 0.3}
robots:
  count: 6
  start: {center: [0.8, 0.8], radius: 0.5}
