"""When the terrain stops a robot, from its odometry, its cliff sensor and what it hears: no neighbour is
needed to detect, and a heard robot close by explains a stop (that is traffic, not terrain).

- at a cliff: the cliff sensor has read a drop ahead for `stuck_time`, the robot made no progress
  meanwhile (the cliff guard holds it), and the light lies ahead (its own light slope, when known);
- blocked: no progress for `stuck_time` after travelling (`moving_progress` in the `stuck_time` before),
  with no heard robot within `block_clearance` (without a cliff sensor: fell into the trench);
- at a ramp: no progress over `stuck_time` while commanded forward all along at a speed that would have
  covered twice `stuck_progress` on the flat (`pushing_speed`)
  (no travel before is needed), no heard robot ahead within `block_clearance`, the cliff sensor reading
  floor, no proximity ray within 50 deg of the heading reading anything nearer than `ramp_clear` (a wall or an
  obstacle would), and the light ahead. A robot pitched up at a ramp's foot sees over the ramp: its forward
  rays read clear;
- pushing: the layer itself wished to drive forward on every tick of the last 2 `stuck_time`, so a stop
  on the way to the meeting point is the terrain's doing, not the layer's.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from collabots_ros.behaviour.assembly.params import AssemblyParams
from collabots_ros.behaviour.gradient import LightSlope
from collabots_ros.behaviour.layers.shared import Memory
from collabots_ros.behaviour.layers.steering import wrap
from collabots_ros.behaviour.perception import Neighbour, Perception

_AHEAD = math.radians(50.0)  # rad either side of the heading: the rays that would see a wall in front


def pushing_speed(prm: AssemblyParams) -> float:
    """The least forward command (m/s) that, held for stuck_time on the flat, covers twice stuck_progress: a
    robot commanded at it or faster that made no progress is held (the drive's integrator then pushes
    with the motors' whole force). Half travel_speed (0.1 m/s) was used first: that is the search layer's
    floor (pso_min_speed), which it commands times the cosine of its heading error, so a robot it pushes
    into a ramp's foot a little askew read as not trying. The threshold now follows from the stall test's
    own distance instead of from another layer's speed."""
    return 2.0 * prm.stuck_progress / prm.stuck_time


def light_ahead(p: Perception, slope: LightSlope) -> bool:
    """The own light-slope heading lies within 90 deg of the yaw (an unknown light slope counts as ahead)."""
    h = slope.heading(p.t)
    return not math.isfinite(h) or math.cos(wrap(h - p.yaw)) > 0.0


@dataclass
class TerrainDetector:
    params: AssemblyParams
    track: deque = field(default_factory=deque)  # (t, x, y) odometry history for the stuck test
    wished: deque = field(default_factory=deque)  # (t, v) the layer's own forward wishes while travelling
    drop_since: float = math.nan  # sim time the cliff sensor started reading a drop ahead
    driven: deque = field(default_factory=deque)  # (t, v) the controller's forward commands, last stuck_time

    def observe(self, p: Perception, commanded_v: float = 0.0) -> bool:
        """Record odometry, the last forward command and the cliff reading; True while the cliff sensor reads
        a drop ahead."""
        prm = self.params
        self.track.append((p.t, p.x, p.y))
        self.driven.append((p.t, commanded_v))
        while self.driven and p.t - self.driven[0][0] > prm.stuck_time + 0.05:
            self.driven.popleft()
        while self.track and p.t - self.track[0][0] > 2.0 * prm.stuck_time + 0.2:
            self.track.popleft()
        drop = p.cliff > prm.cliff_drop  # nan (no cliff sensor) compares False
        if not drop:
            self.drop_since = math.nan
        elif not math.isfinite(self.drop_since):
            self.drop_since = p.t
        return drop

    def note_wish(self, t: float, v: float | None) -> None:
        """The layer's forward wish while travelling to the call; None: not travelling (forget)."""
        if v is None:
            self.wished.clear()
            return
        self.wished.append((t, v))
        while self.wished and t - self.wished[0][0] > 2.0 * self.params.stuck_time:
            self.wished.popleft()

    def stalled(self, p: Perception) -> bool:
        """Less than stuck_progress travelled over the last stuck_time (False without that much history)."""
        old = [(x, y) for t, x, y in self.track if t <= p.t - self.params.stuck_time]
        return bool(old) and math.hypot(p.x - old[-1][0], p.y - old[-1][1]) < self.params.stuck_progress

    def at_cliff(self, p: Perception, slope: LightSlope) -> bool:
        """Held at a lip with the light ahead (an unknown light slope counts as ahead)."""
        prm = self.params
        if p.on_target or not math.isfinite(self.drop_since) or p.t - self.drop_since < prm.stuck_time:
            return False
        if not self.stalled(p):
            return False
        return light_ahead(p, slope)

    def at_ramp(self, p: Perception, peers: dict[int, Neighbour], m: Memory, slope: LightSlope) -> bool:
        """Held without a drop and with nothing in front (a cliff sensor is needed to tell), the light ahead.

        Unlike `blocked` it needs no travel before the stall: the commanded speed says the robot is trying,
        and a robot that arrived at the foot beside another (heard within block_clearance) must still call
        once that one has gone. Only a heard robot ahead explains the stop."""
        prm = self.params
        if p.on_target or m.target is not None or not math.isfinite(p.cliff) or math.isfinite(self.drop_since):
            return False
        # it was driving forward all along: a robot that stopped (or was stopped) is not held by terrain
        if not self.driven or p.t - self.driven[0][0] < prm.stuck_time - 0.05:
            return False
        if any(v < pushing_speed(prm) for _, v in self.driven) or not self.stalled(p):
            return False
        ahead = np.abs(np.arctan2(np.sin(p.ray_angles), np.cos(p.ray_angles))) <= _AHEAD
        if np.any(p.ranges[ahead] < prm.ramp_clear):
            return False
        for n in peers.values():
            dx, dy = n.x - p.x, n.y - p.y
            if math.hypot(dx, dy) <= prm.block_clearance and abs(wrap(math.atan2(dy, dx) - p.yaw)) <= _AHEAD:
                return False
        return light_ahead(p, slope)

    def pushing(self, p: Perception) -> bool:
        """This layer wished to drive forward on every tick of the last 2 stuck_time (not turning in place)."""
        horizon = p.t - 2.0 * self.params.stuck_time
        return bool(self.wished) and self.wished[0][0] <= horizon + 0.15 and all(v > 0.0 for _, v in self.wished)

    def blocked(self, p: Perception, peers: dict[int, Neighbour], m: Memory, travelled: bool = True) -> bool:
        """No progress for stuck_time (after travelling, if `travelled`), and no heard robot to explain it."""
        prm = self.params
        if p.on_target or m.target is not None or not self.track:
            return False
        t0 = p.t - prm.stuck_time
        if self.track[0][0] > t0 - prm.stuck_time + 0.05:
            return False  # not enough history yet
        def at(t: float) -> tuple[float, float]:
            k = min(range(len(self.track)), key=lambda i: abs(self.track[i][0] - t))
            return self.track[k][1], self.track[k][2]
        a, b = at(t0 - prm.stuck_time), at(t0)
        recent = math.hypot(p.x - b[0], p.y - b[1])
        before = math.hypot(b[0] - a[0], b[1] - a[1])
        if recent >= prm.stuck_progress or (travelled and before < prm.moving_progress):
            return False
        return all(math.hypot(n.x - p.x, n.y - p.y) > prm.block_clearance for n in peers.values())
