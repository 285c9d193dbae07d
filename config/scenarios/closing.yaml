# A passage closes mid-run: the wall of `wall` with two openings, the nearer one (y 1.0-1.6, next to the
# light's line) closed at sim 25 s. Trails laid through it lead into the new obstacle; evaporation and
# limiting must let the colony forget them and use the far opening (y 2.2-3.0). docs/trails.md.
name: closing
seed: 3
arena: {width: 4.0, height: 3.0}
terrain:
  roughness: 0.002
  resolution: 32
  obstacles:
    - {shape: box, center: [2.0, 0.5], size: [0.2, 1.0], height: 0.2}
    - {shape: box, center: [2.0, 1.9], size: [0.2, 0.6], height: 0.2}
targets:
  - center: [3.3, 0.8]
    radius: 0.4
    light: {intensity: 1.0, d0: 1.0, height: 0.3}
robots:
  count: 6
  start: {center: [0.8, 1.0], radius: 0.6}
events:
  - at: 25.0
    close: {shape: box, center: [2.0, 1.3], size: [0.2, 0.6], height: 0.2}
