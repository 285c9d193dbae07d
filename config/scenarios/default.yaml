# Default experiment: 12 robots start scattered over a 6 x 6 m arena (random search first, guided once
# the light says something) and must find one lit target disc in the north-east, around a few
# obstacles, on mild roughness. The light spreads wider (d0 1.5 m) than in `small` so its slope is
# above the light noise (0.01) within about 3.5 m of the lamp.
name: default
seed: 0
arena: {width: 6.0, height: 6.0}
terrain:
  roughness: 0.005        # m, heightfield amplitude
  resolution: 48          # cells per side (0.125 m cells)
  obstacles:
    - {shape: box, center: [1.5, 4.5], size: [0.5, 0.5], height: 0.2}
    - {shape: box, center: [4.6, 1.4], size: [1.2, 0.3], height: 0.2}
    - {shape: cylinder, center: [2.2, 1.2], radius: 0.25, height: 0.2}
    - {shape: cylinder, center: [3.2, 3.2], radius: 0.2, height: 0.2}
  difficult_zones: []
targets:
  - center: [4.6, 4.6]
    radius: 0.5
    light: {intensity: 1.0, d0: 1.5, height: 0.3}
robots:
  count: 12
  start: {center: [2.6, 2.6], radius: 2.0}
  min_spacing: 0.25
