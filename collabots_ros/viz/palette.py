"""Colours shared by the live markers, the arena picture and the animation, so all three read alike."""
from __future__ import annotations

RGBA = tuple[float, float, float, float]

# subsumption layers (RobotState.LAYER_*): one colour each, same order
LAYER_NAMES = ("avoid", "wander", "guided", "congregate", "perimeter", "assembly")
LAYER_COLOURS: tuple[RGBA, ...] = (
    (0.86, 0.16, 0.16, 1.0),  # avoid: red
    (0.55, 0.55, 0.55, 1.0),  # wander: grey
    (0.20, 0.45, 0.90, 1.0),  # guided (PSO / gradient): blue
    (1.00, 0.60, 0.10, 1.0),  # congregate: orange
    (0.10, 0.70, 0.30, 1.0),  # perimeter: green
    (0.60, 0.30, 0.80, 1.0),  # assembly: purple
)
UNKNOWN_LAYER: RGBA = (0.15, 0.15, 0.15, 1.0)  # no pose heard from the robot yet

ARENA: RGBA = (0.25, 0.25, 0.25, 1.0)
OBSTACLE: RGBA = (0.35, 0.30, 0.28, 0.9)
GAP: RGBA = (0.20, 0.12, 0.05, 0.55)
SLOPE: RGBA = (0.80, 0.65, 0.30, 0.45)
TARGET: RGBA = (1.00, 0.85, 0.10, 0.45)
RING: RGBA = (0.00, 0.70, 0.75, 1.0)
LINK: RGBA = (0.05, 0.05, 0.05, 1.0)
COMM_RANGE: RGBA = (0.30, 0.50, 0.90, 0.25)
# Chirp.kind: COME_HITHER, TARGET_FOUND, ASSEMBLE, ASSEMBLE_HINGED
CHIRP_COLOURS: tuple[RGBA, ...] = ((1.0, 0.45, 0.0, 0.9), (0.95, 0.80, 0.0, 0.9), (0.60, 0.30, 0.80, 0.9),
                                   (0.35, 0.20, 0.60, 0.9))
KILLED: RGBA = (0.0, 0.0, 0.0, 1.0)


def layer_colour(layer: int | None) -> RGBA:
    if layer is None or not 0 <= layer < len(LAYER_COLOURS):
        return UNKNOWN_LAYER
    return LAYER_COLOURS[layer]


def pheromone_colour(strength: float) -> RGBA:
    """strength in [0, 1] (tau / tau_max): pale violet, faint, to deep magenta, opaque."""
    s = min(max(strength, 0.0), 1.0)
    return (0.85 - 0.25 * s, 0.55 - 0.5 * s, 0.95 - 0.25 * s, 0.25 + 0.75 * s)
