"""Every tunable of layer 5 (SI units: m, s, rad), validated on construction."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from collabots_ros.behaviour.params import BehaviourError, BehaviourParams
from collabots_ros.behaviour.perception import Neighbour

_BODY = BehaviourParams()


@dataclass(frozen=True)
class AssemblyParams:
    # the body and its steering law are the controller's: one default each (BehaviourParams)
    robot_radius: float = _BODY.robot_radius  # m
    max_omega: float = _BODY.max_omega  # rad/s
    k_heading: float = _BODY.k_heading  # omega = k_heading * heading error
    travel_speed: float = 0.2  # m/s to the meeting point
    chain_speed: float = 0.2  # m/s of the linked chain
    dock_speed: float = 0.06  # m/s for the last centimetres into contact
    stuck_time: float = 1.5  # s without progress => blocked
    stuck_progress: float = 0.04  # m; displacement over stuck_time below this is "no progress"
    moving_progress: float = 0.15  # m over the stuck_time before: the robot was travelling
    block_clearance: float = 0.25  # m; a heard robot this close (centre) explains being blocked
    meet_back: float = 1.4  # m behind the caller (against its heading) to meet: room for a chain grown at its head
    arrive_radius: float = 0.08  # m; at the seed / staging point
    chain_reach: float = 1.5  # m from M within which heard members belong to this call's chain
    dock_standoff: float = 0.25  # m behind the dock point where a joiner lines up
    queue_spacing: float = 0.3  # m between joiners waiting behind the staging point
    contact_range: float = 0.19  # m; the world's 2 r + attach tolerance
    align_tolerance: float = 0.08  # rad before driving into contact
    chain_length: int = 5  # members at which the chain sets off at once
    chain_min: int = 3  # members enough to set off when no joiner is heard
    join_wait: float = 6.0  # s without a heard joiner before a chain of chain_min sets off
    vote_self: float = 0.2  # weight of the own light-slope heading in the vote update
    pass_margin: float = 0.45  # m the rear-most member must get past the call point
    cross_timeout: float = 40.0  # s of collective drive before giving up (backing off the trench, then detaching)
    back_time: float = 2.0  # s a stalled chain reverses before it tries again, or before it detaches on giving up
    chirp_period: float = 1.0  # s between the caller's ASSEMBLE chirps
    call_duration: float = 120.0  # s the caller keeps chirping
    link_retry: float = 1.0  # s between link requests to the same robot
    link_ttl: float = 2.0  # s a linked neighbour may stay silent before the link is dropped
    heading_window: float = 6.0  # s of (position, light) samples behind the light-slope heading
    cliff_drop: float = 0.02  # m; a cliff reading above this is a drop ahead (the floor's roughness is mm)
    # a ramp (blocked with no drop ahead, nothing in front, the light ahead): a hinged chain pushes up it
    ramp_chain_length: int = 8  # members a hinged chain sets off with (held, it takes more on): 8 x 1.5 N lift 6.5 bodies up 20 deg
    ramp_meet_back: float = 0.4  # m behind a ramp caller to meet: the chain grows back from the foot
    ramp_pass: float = 1.4  # m past the call point along the chain before a hinged chain lets go: a 1 m ramp 35 deg askew
    ramp_clear: float = 0.3  # m; a proximity ray within 50 deg of the heading reading less is a wall, not a ramp

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise BehaviourError(f"AssemblyParams.{f.name}: must be a finite number >= 0 (got {v!r})")
        for name in ("robot_radius", "stuck_time", "contact_range", "chain_speed", "dock_speed", "heading_window"):
            if getattr(self, name) <= 0:
                raise BehaviourError(f"AssemblyParams.{name}: must be > 0 (got {getattr(self, name)!r})")
        if int(self.chain_min) != self.chain_min or self.chain_min < 2:
            raise BehaviourError(f"AssemblyParams.chain_min: must be an integer >= 2 (got {self.chain_min!r})")
        if int(self.chain_length) != self.chain_length or self.chain_length < self.chain_min:
            raise BehaviourError(f"AssemblyParams.chain_length: must be an integer >= chain_min (got {self.chain_length!r})")
        if int(self.ramp_chain_length) != self.ramp_chain_length or self.ramp_chain_length < 2:
            raise BehaviourError("AssemblyParams.ramp_chain_length: must be an integer >= 2 "
                                 f"(got {self.ramp_chain_length!r})")
        if self.contact_range <= 2 * self.robot_radius:
            raise BehaviourError(f"AssemblyParams.contact_range: must be > 2*robot_radius (got {self.contact_range!r})")


AssemblyNeighbour = Neighbour  # a heard RobotState; Neighbour carries `links` and `heading_vote`
