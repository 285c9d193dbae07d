"""Layer 3: a come-hither call is known: go to the nearest point of the ring around the target."""

from __future__ import annotations

import math
from dataclasses import dataclass

from collabots_ros.behaviour.layers.shared import Memory
from collabots_ros.behaviour.layers.steering import Wish, ring_radius, steer
from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.behaviour.perception import Layer, Perception


@dataclass
class CongregateLayer:
    """Layer 3: a come-hither call is known: go to the nearest point of the ring around the target.

    Before any call, a neighbour that reports being on the disc (and probing it) is a cue too:
    keep yield_distance from it and wait, so the finder's chords are not blocked by a crowd.
    """

    params: BehaviourParams
    layer: int = Layer.CONGREGATE

    def propose(self, p: Perception, m: Memory) -> Wish | None:
        if m.target is None:
            return self._wait(p, m)
        R = ring_radius(m.target, self.params)
        dx, dy = p.x - m.target.x, p.y - m.target.y
        d = math.hypot(dx, dy)
        if d < 1e-6:
            dx, dy, d = 1.0, 0.0, 1.0
        gx, gy = m.target.x + R * dx / d, m.target.y + R * dy / d
        ex, ey = gx - p.x, gy - p.y
        dist = math.hypot(ex, ey)
        if dist < 1e-9:
            return Wish(0.0, 0.0)
        s = min(self.params.congregate_speed, dist)
        # a dead robot on the straight line in: go round it (a heard one moves on, a wall is the trail's)
        if (slide := m.detour.wish(p, m, self.params, m.target.x, m.target.y, d - R, 1.0, s)) is not None:
            return steer(*slide, p.yaw, self.params, reverse=False)
        return steer(s * ex / dist, s * ey / dist, p.yaw, self.params, reverse=False)

    def _wait(self, p: Perception, m: Memory) -> Wish | None:
        """A neighbour is probing the disc: keep yield_distance from it and wait for its call."""
        c = m.claimant
        if c is None or m.probing:
            return None
        dx, dy = p.x - c.x, p.y - c.y
        d = math.hypot(dx, dy)
        # never wait ON the disc: a waiter there reads on_target, is itself a claimant, and a prober
        # with a higher id aborts for it while it waits for that prober (deadlock seen over the runtime)
        if d >= self.params.yield_distance and not p.on_target:
            return Wish(0.0, 0.0)
        if d < 1e-6:
            dx, dy, d = math.cos(p.yaw), math.sin(p.yaw), 1.0
        s = self.params.congregate_speed
        return steer(s * dx / d, s * dy / d, p.yaw, self.params, reverse=True)
