"""Layer 0: the protection filter applied last to whatever layer won, and avoidance as a behaviour."""

from __future__ import annotations

import math
from dataclasses import dataclass

from collabots_ros.behaviour.layers.shared import Memory, obstacles
from collabots_ros.behaviour.layers.steering import Wish, clamp, steer, wrap
from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.behaviour.perception import Layer, Perception


def protect(w: Wish, p: Perception, m: Memory, params: BehaviourParams) -> Wish:
    """Layer 0 as the protection filter: slow and turn away from whatever is in the way.

    Only the speed in the direction of travel is cut (never increased), so a stopped robot
    stays stopped; turning in place is always allowed for a round robot.
    """
    if w.v == 0.0:
        return w
    ahead = 0.0 if w.v > 0 else math.pi
    nearest, bearing = math.inf, 0.0
    for ang, clear in obstacles(p, m, params):
        off = wrap(ang - ahead)
        if abs(off) <= params.safety_cone and clear < nearest:
            nearest, bearing = clear, off
    if nearest >= params.avoid_distance:
        return w
    scale = (nearest - params.stop_distance) / (params.avoid_distance - params.stop_distance)
    v = w.v * max(0.0, min(1.0, scale))
    # turn the travel direction away from the obstacle's side, harder when closer
    turn = params.k_avoid * (1.0 - max(0.0, nearest) / params.avoid_distance)
    side = -1.0 if bearing >= 0.0 else 1.0
    if w.v < 0:
        side = -side
    omega = clamp(w.omega + side * turn, params.max_omega)
    return Wish(v, omega)


@dataclass
class AvoidLayer:
    """Layer 0 as a behaviour: back away from anything closer than avoid_distance."""

    params: BehaviourParams
    layer: int = Layer.AVOID

    def propose(self, p: Perception, m: Memory) -> Wish | None:
        close = [(a, c) for a, c in obstacles(p, m, self.params) if c < self.params.avoid_distance]
        if not close:
            return None
        ang, _ = min(close, key=lambda ac: ac[1])
        # move straight away from the nearest obstacle (robot frame -> world frame)
        away = p.yaw + ang + math.pi
        s = 0.5 * self.params.max_speed
        return steer(s * math.cos(away), s * math.sin(away), p.yaw, self.params)
