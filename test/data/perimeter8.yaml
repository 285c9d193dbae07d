# Eight robots for the perimeter integration test: seven start near the south-west corner, robot 7
# starts alone in the north-west corner, out of chirp range (1.5 m) of every other robot and of the
# ring, so it can only be called once a relay chain (or its own search) brings it within range.
name: perimeter8
seed: 4
arena: {width: 4.0, height: 4.0}
terrain:
  roughness: 0.003
  resolution: 32
  obstacles: []
  difficult_zones: []
targets:
  - center: [3.1, 3.1]
    radius: 0.4
    light: {intensity: 1.0, d0: 1.0, height: 0.3}
robots:
  count: 8
  positions: [[0.5, 0.5], [0.9, 0.5], [1.3, 0.5], [0.5, 0.9], [0.9, 0.9], [1.3, 0.9], [0.7, 1.3],
              [0.4, 3.6]]
