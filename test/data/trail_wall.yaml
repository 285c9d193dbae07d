# Like config/scenarios/wall.yaml (its wall here reaching y 2.1) with one robot near the wall, for the trail-following
# runtime test: the straight line and the light lead into the wall, the trail given to it through the opening.
name: trail_wall
seed: 1
arena: {width: 4.0, height: 3.0}
terrain:
  roughness: 0.002
  resolution: 32
  obstacles:
    - {shape: box, center: [2.0, 1.05], size: [0.2, 2.1], height: 0.2}
targets:
  - center: [3.3, 0.8]
    radius: 0.4
    light: {intensity: 1.0, d0: 1.0, height: 0.3}
robots:
  count: 1
  positions: [[1.4, 1.5]]
