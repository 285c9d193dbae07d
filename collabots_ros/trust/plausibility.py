"""Is what a neighbour says plausible? Pure: no rclpy, no behaviour.

Two kinds of check, both counted by reason where they refuse:
- on one message alone (its ids, finite values, positions within `position_limit`, strengths, edge lists):
  `state_reject_reason`, `chirp_reject_reason`, `deposit_reject_reason`, the message's fields handed to
  collabots_ros.trust.neighbourhood's check_*;
- on a heard chirp against what the robot heard on /swarm/pose (docs/behaviour.md, "Trusting a chirp"):
  `implausible` (its sender is a robot heard near where the chirp says it is, a hops-0 chirp comes from its
  origin, an ASSEMBLE meeting point lies inside the robot's MapBounds and near the sender) and `backed` (the
  sender's own RobotState advertises the chirp's target area). behaviour/chirp.py's ChirpRelay calls them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from collabots_ros.trust.neighbourhood import Limits, check_chirp, check_deposit, check_state

if TYPE_CHECKING:
    from collabots_msgs.msg import Chirp, PheromoneDeposit, RobotState

# a chirp's sender position may differ from its last RobotState by this plus 2 * max_speed * age
POSITION_SLACK = 0.3  # m: odometry noise and one state period of motion
# a sender's advertised target agrees with the chirp's when their centres are within max(radius, this)
TARGET_AGREEMENT = 0.3  # m
# a sender's RobotState older than this many neighbour_ttl does not vouch for its chirps
STATE_AGE_TTLS = 4.0
# an ASSEMBLE meeting point lies at most this far from the sender per hop (the caller meets meet_back behind)
MEET_REACH = 3.0  # m
MEETING_KINDS = (2, 3)  # Chirp.ASSEMBLE, ASSEMBLE_HINGED (behaviour.perception.ASSEMBLE_KINDS): a meeting point


# --- one message alone -------------------------------------------------------------------------
def state_reject_reason(m: RobotState, lim: Limits) -> str | None:
    return check_state(m.robot_id, m.x, m.y, m.velocity.linear.x, m.velocity.linear.y, m.velocity.angular.z,
                       m.fitness, m.best_x, m.best_y, m.best_fitness, lim)


def chirp_reject_reason(m: Chirp, lim: Limits) -> str | None:
    return check_chirp(m.sender_id, m.origin_id, m.x, m.y, m.target.x, m.target.y, m.target_radius,
                       m.strength, lim, kind=m.kind, hops=m.hops)


def deposit_reject_reason(m: PheromoneDeposit, n_places: int, lim: Limits) -> str | None:
    return check_deposit(m.sender_id, m.x, m.y, list(m.edge_from), list(m.edge_to), list(m.amounts),
                         n_places=n_places, lim=lim, deposit_id=m.deposit_id)


# --- a heard chirp against the heard RobotStates ----------------------------------------------
@dataclass(frozen=True)
class MapBounds:
    """The rectangle this robot knows it lives in (its map's extent, world frame, m); not the simulated
    arena (sim/scenario.Arena), which the robot does not see."""

    x_min: float
    y_min: float
    x_max: float
    y_max: float

    def contains(self, x: float, y: float) -> bool:
        return self.x_min <= x <= self.x_max and self.y_min <= y <= self.y_max


def implausible(c, neighbours: dict, t: float, params, bounds: MapBounds | None) -> str | None:
    """Why a chirp (a behaviour.perception.ChirpHeard) must not be used or relayed (a reason to count), or
    None. neighbours: the heard Neighbours by id; params: the BehaviourParams (neighbour_ttl, max_speed).
    Static checks (finite values, ids, strength) are chirp_reject_reason's; these need what the robot heard."""
    n = neighbours.get(c.sender)
    if n is None or t - n.stamp > STATE_AGE_TTLS * params.neighbour_ttl:
        return "chirp sender not heard on /swarm/pose"
    age = abs(t - n.stamp)
    if math.hypot(c.x - n.x, c.y - n.y) > POSITION_SLACK + 2.0 * params.max_speed * age:
        return "chirp sender not where its RobotState says"
    if c.hops == 0 and c.origin != c.sender:
        return "hops-0 chirp not from its origin"
    if c.kind in MEETING_KINDS:
        if bounds is not None and not bounds.contains(c.target_x, c.target_y):
            return "meeting point outside the arena"
        if math.hypot(c.target_x - c.x, c.target_y - c.y) > MEET_REACH * (c.hops + 1):
            return "meeting point far from the sender"
    return None


def backed(c, n) -> bool | None:
    """Does the sender's RobotState (its Neighbour n) advertise the chirp's target area? None: it advertises
    none (yet)."""
    if not (math.isfinite(n.target_x) and math.isfinite(n.target_y)):
        return None
    return math.hypot(c.target_x - n.target_x, c.target_y - n.target_y) <= max(c.target_radius, TARGET_AGREEMENT)
