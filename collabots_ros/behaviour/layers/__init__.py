"""The subsumption layers, one module each (docs/behaviour.md); what they share is in steering.py and shared.py.

    steering.py    Wish, wrap, clamp, steer, steer_heading, ring_radius
    shared.py      Memory, Behaviour, arbitrate; the obstacle view and the Detour round a body (layers 3, 4)
    avoid.py       layer 0: the protection filter (protect) and AvoidLayer
    wander.py      layer 1: WanderLayer
    guided.py      layer 2: GuidedSearchLayer (PSO on the light) and Stigmergy (the trail walk)
    congregate.py  layer 3: CongregateLayer
    perimeter.py   layer 4: the finder's TargetProbe, the ring rule and PerimeterLayer
Layer 5 is behaviour/assembly (SelfAssembly).
"""

from collabots_ros.behaviour.layers.avoid import AvoidLayer, protect
from collabots_ros.behaviour.layers.congregate import CongregateLayer
from collabots_ros.behaviour.layers.guided import GuidedSearchLayer, Stigmergy
from collabots_ros.behaviour.layers.perimeter import PerimeterLayer, TargetProbe
from collabots_ros.behaviour.layers.shared import Behaviour, Memory, arbitrate
from collabots_ros.behaviour.layers.steering import Wish, clamp, ring_radius, steer, steer_heading, wrap
from collabots_ros.behaviour.layers.wander import WanderLayer

__all__ = [
    "AvoidLayer", "Behaviour", "CongregateLayer", "GuidedSearchLayer", "Memory", "PerimeterLayer",
    "Stigmergy", "TargetProbe", "WanderLayer", "Wish", "arbitrate", "clamp", "protect", "ring_radius",
    "steer", "steer_heading", "wrap",
]
