# The light misleads: a wall across the arena between the start and the target, with one opening far from
# the light's line. Phototaxis alone presses into the wall at y ~ 0.8; the way round is through the
# opening at y 1.2-3.0 (docs/behaviour.md, "Stigmergic navigation"; measured in docs/trails.md). The robots
# starting highest have a free line past the wall's end and lay the first trail; the others' line is blocked.
name: wall
seed: 3
arena: {width: 4.0, height: 3.0}
terrain:
  roughness: 0.002
  resolution: 32
  obstacles:
    - {shape: box, center: [2.0, 0.6], size: [0.2, 1.2], height: 0.2}
targets:
  - center: [3.3, 0.8]
    radius: 0.4
    light: {intensity: 1.0, d0: 1.0, height: 0.3}
robots:
  count: 6
  start: {center: [0.8, 1.3], radius: 0.8}
