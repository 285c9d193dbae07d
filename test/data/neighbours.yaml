# Six robots at known places for the neighbour-range test (comm_range 1.0 m, filter margin 0.3 m):
#   0-1 0.6 m apart (in range); 2-3 0.7 m and 3-4 0.85 m (in range); 2-4 1.11 m
#   (outside comm_range, inside the filter box: dropped by the distance check); 5 alone.
name: neighbours
seed: 3
arena: {width: 10.0, height: 10.0}
terrain: {roughness: 0.0, resolution: 32, obstacles: [], difficult_zones: []}
targets:
  - {center: [9.0, 1.0], radius: 0.3}
robots:
  count: 6
  positions: [[1.0, 1.0], [1.6, 1.0], [4.0, 4.0], [4.7, 4.0], [4.7, 4.85], [8.5, 8.5]]
