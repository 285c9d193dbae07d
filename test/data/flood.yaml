# Two robots 0.6 m apart (comm_range 1.0 m) for the oversized-message flood test.
name: flood
seed: 3
arena: {width: 10.0, height: 10.0}
terrain: {roughness: 0.0, resolution: 32, obstacles: [], difficult_zones: []}
targets:
  - {center: [9.0, 1.0], radius: 0.3}
robots:
  count: 2
  positions: [[1.0, 1.0], [1.6, 1.0]]
