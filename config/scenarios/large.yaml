# A large swarm at the default scenario's density (3 m^2 of arena per robot): 200 robots on 24.5 x 24.5 m,
# starting in a disc in the south-west, one lit target in the north-east large enough for 200 on its ring
# (a ring of radius 6.9 m is 43 m round: one body every 0.22 m, a body is 0.16 m across). For scaling runs (docs/scaling.md):
#   swarm --scenario large                  200 robots
#   swarm --scenario large --robots 100     fewer in the same arena
name: large
seed: 0
arena: {width: 24.5, height: 24.5}
terrain:
  roughness: 0.005
  resolution: 64
  obstacles:
    - {shape: box, center: [6.0, 18.0], size: [1.0, 1.0], height: 0.2}
    - {shape: cylinder, center: [18.0, 6.0], radius: 0.5, height: 0.2}
  difficult_zones: []
targets:
  - center: [17.0, 17.0]
    radius: 6.0
    light: {intensity: 1.0, d0: 6.0, height: 0.3}
robots:
  count: 200
  start: {center: [5.0, 5.0], radius: 4.5}
  min_spacing: 0.25
