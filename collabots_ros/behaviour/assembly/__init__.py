"""Layer 5: self-assembly into a chain to cross terrain too difficult for one robot (a gap).

Paper: "If the terrain proves too difficult for a single robot, the group should self-assemble into a
larger entity and collectively navigate to the target." Local rules only, no leader chosen by anyone:

1. Detection (detect.py): a robot that was travelling, then makes no progress for `stuck_time` while no
   heard robot blocks it, is stopped by the terrain; one whose cliff sensor reads a drop ahead, the light
   beyond it, is held at a lip. It chirps ASSEMBLE with a meeting point M `meet_back` behind itself
   (opposite its heading); a robot stopped in a trench stays where it is.
2. Joining (phases.py): a robot that hears a call goes to M. With no chain member heard near M it seeds a
   chain there (facing its light-slope heading). Otherwise it queues behind the chain's end (members
   advertise `heading_vote` and `links`), aligns, drives into contact and asks for a link
   (`link_requests`, links.py); the world refuses unless in contact.
3. Collective motion (consensus.py, phases.py): linked members keep averaging heading votes with their
   linked neighbours (circular mean, plus a little of their own light slope), and set off together when
   the chain has `chain_length` members, or `chain_min` and no joiner was heard for `join_wait`. They
   drive the agreed heading until the rear-most member is `pass_margin` past the call point, then detach.

Pure: no rclpy, no pybullet. The robot node feeds Perception/Memory (neighbours as AssemblyNeighbour,
i.e. RobotState with `links` and `heading_vote`), sends `outbox` chirps and `link_requests` to
/world/link, reports each answer with `link_result`, and publishes `advertised()` in RobotState.

    params.py     AssemblyParams (every tunable, validated)
    detect.py     when the terrain stops a robot: cliff, stall, blocked
    links.py      the links this robot holds, asks for and hears of
    consensus.py  the chain's heading vote (circular mean)
    phases.py     Phase, the call, and what the robot does in each phase
    layer.py      SelfAssembly: the Behaviour (propose) that ties them together
"""

from collabots_ros.behaviour.assembly.consensus import circular_mean
from collabots_ros.behaviour.assembly.layer import SelfAssembly, assemble_calls
from collabots_ros.behaviour.assembly.params import AssemblyNeighbour, AssemblyParams
from collabots_ros.behaviour.assembly.phases import Call, Phase
from collabots_ros.behaviour.gradient import LightSlope

__all__ = [
           "AssemblyNeighbour",
           "AssemblyParams",
           "Call",
           "LightSlope",
           "Phase",
           "SelfAssembly",
           "assemble_calls",
           "circular_mean",
]
