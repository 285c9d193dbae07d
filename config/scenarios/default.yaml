# Default experiment: 12 robots start scattered over the middle of an 8 x 8 m arena (random search first,
# guided once the light says something) and must find one lit target disc near the north-east corner,
# around a few obstacles, on mild roughness. The light spreads wider (d0 1.5 m) than in `small`
# so its slope is above the light noise (0.01) within about 3.5 m of the lamp.
name: default
seed: 0
arena: {width: 8.0, height: 8.0}
terrain:
  roughness: 0.005        # m, heightfield amplitude
  resolution: 64          # cells per side (0.125 m cells)
  obstacles:
    - {shape: box, center: [3.0, 3.0], size: [0.6, 0.6], height: 0.2}
    - {shape: box, center: [5.5, 2.0], size: [1.5, 0.3], height: 0.2}
    - {shape: cylinder, center: [2.0, 5.5], radius: 0.3, height: 0.2}
    - {shape: cylinder, center: [4.8, 4.8], radius: 0.25, height: 0.2}
  difficult_zones: []
targets:
  - center: [6.5, 6.5]
    radius: 0.5
    light: {intensity: 1.0, d0: 1.5, height: 0.3}
robots:
  count: 12
  start: {center: [4.6, 4.6], radius: 2.0}
  min_spacing: 0.25
