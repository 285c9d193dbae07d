"""What the subsumption layers share: the controller's Memory, the Behaviour protocol and the arbitration,
the obstacle view (rays and heard robots, hits no neighbour explains, a body in the way) and the Detour
round such a body that layers 3 and 4 both take.

A layer that returns a Wish speaks and suppresses every lower layer; None means "no opinion".
All layers run every tick (lower layers keep their state current while suppressed), and the
protection filter (layer 0, avoid.py) is applied last to whatever won.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from collabots_ros.behaviour.chirp import TargetEstimate
from collabots_ros.behaviour.layers.steering import Wish, wrap
from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.behaviour.perception import Layer, Neighbour, Perception


class Probe(Protocol):
    """What the memory asks of layer 4's target probe (perimeter.py: TargetProbe): is it under way."""

    @property
    def active(self) -> bool: ...


@dataclass
class Memory:
    """The controller's small memory, shared read/write by the layers."""

    robot_id: int
    neighbours: list[Neighbour] = field(default_factory=list)  # fresh ones only
    target: TargetEstimate | None = None
    probe: Probe | None = None  # layer 4's TargetProbe (perimeter.py)
    settled: bool = False
    was_on_target: bool = False
    on_ring: bool = False
    perimeter_angle: float = math.nan
    n_best: tuple[np.ndarray, float] | None = None  # best (position, fitness) among neighbours
    claimant: Neighbour | None = None  # lowest-id neighbour on the disc that has no estimate yet
    detour: Detour = field(default_factory=lambda: Detour())  # getting round a body on the way to the ring
    commanded_v: float = 0.0  # m/s, the forward speed the controller commanded on its last tick

    @property
    def probing(self) -> bool:
        return self.probe is not None and self.probe.active


class Behaviour(Protocol):
    layer: int

    def propose(self, p: Perception, m: Memory) -> Wish | None: ...


def arbitrate(wishes: list[tuple[int, Wish | None]]) -> tuple[int, Wish]:
    """Subsumption: the highest layer that speaks wins; nobody speaking means stand still (layer 0)."""
    best_layer, best = int(Layer.AVOID), Wish(0.0, 0.0)
    top = -1
    for layer, wish in wishes:
        if wish is not None and layer > top:
            top, best_layer, best = layer, int(layer), wish
    return best_layer, best


def obstacles(p: Perception, m: Memory, params: BehaviourParams) -> list[tuple[float, float]]:
    """(bearing in robot frame, clearance from the body surface) of rays and heard robots."""
    out: list[tuple[float, float]] = []
    r = params.robot_radius
    for rng, ang in zip(p.ranges.tolist(), p.ray_angles.tolist()):
        if math.isfinite(rng) and rng < p.range_max:
            out.append((ang, rng - r))
    reach = params.avoid_distance + 2.0 * r
    for n in m.neighbours:
        dx, dy = n.x - p.x, n.y - p.y
        d = math.hypot(dx, dy)
        if d < reach:
            out.append((wrap(math.atan2(dy, dx) - p.yaw), d - 2.0 * r))
    return out


def unexplained(p: Perception, m: Memory, params: BehaviourParams) -> list[tuple[int, float, float, float]]:
    """Ray hits that no heard neighbour explains (a dead or broken robot, a wall): (ray index, world x, y,
    clearance from the body surface). A hit within robot_radius + explain_margin of a neighbour's reported
    centre is that neighbour (its state is up to a message period old)."""
    out: list[tuple[int, float, float, float]] = []
    reach = params.robot_radius + params.explain_margin
    for k, (rng, ang) in enumerate(zip(p.ranges.tolist(), p.ray_angles.tolist())):
        if not (math.isfinite(rng) and rng < p.range_max):
            continue
        qx, qy = p.x + rng * math.cos(p.yaw + ang), p.y + rng * math.sin(p.yaw + ang)
        if any(math.hypot(qx - n.x, qy - n.y) < reach for n in m.neighbours):
            continue
        out.append((k, qx, qy, rng - params.robot_radius))
    return out


# a body, not a wall: the nearby unexplained hits around the blocking ray span at most this many robot radii
# (a wall 0.17 m away spans 0.34 m within +-45 deg) and lie within BODY_FIT radii of one body's centre
BODY_SPAN = 2.2
BODY_FIT = 1.25


def blocking_body(p: Perception, m: Memory, params: BehaviourParams, heading: float,
                  limit: float | None = None) -> tuple[float, float] | None:
    """The world point of the nearest stationary body no heard neighbour explains that stops the robot going
    along world `heading` (clearance under `limit`, by default half-way between stop_distance and
    avoid_distance, within safety_cone), or None: nothing there, a heard robot (it moves on), or a wall (too
    wide to go round)."""
    hits = unexplained(p, m, params)
    if limit is None:
        limit = 0.5 * (params.stop_distance + params.avoid_distance)
    way = [h for h in hits if h[3] < limit
           and abs(wrap(math.atan2(h[2] - p.y, h[1] - p.x) - heading)) <= params.safety_cone]
    if not way:
        return None
    k0, qx, qy, c0 = min(way, key=lambda h: h[3])
    # the run of adjacent rays whose hits are about as near as the blocking one: one surface
    n_rays = len(p.ranges)
    by_ray = {h[0]: h for h in hits if h[3] < c0 + 2.0 * params.robot_radius}
    run = [(qx, qy)]
    for step in (1, -1):
        k = (k0 + step) % n_rays
        while k in by_ray and k != k0 and len(run) < n_rays:
            run.append(by_ray[k][1:3])
            k = (k + step) % n_rays
    # a body: every hit of the run lies on one circle of robot_radius behind the blocking hit (a wall pressed
    # close, seen by 8 rays at 45 deg, spans little but lies on a line, not on that circle)
    r = params.robot_radius
    d0 = math.hypot(qx - p.x, qy - p.y)
    bx, by = qx + r * (qx - p.x) / d0, qy + r * (qy - p.y) / d0
    if any(math.dist(q, (bx, by)) > BODY_FIT * r for q in run):
        return None
    if max(math.dist(a, b) for a in run for b in run) > BODY_SPAN * r:
        return None
    return qx, qy


@dataclass
class Detour:
    """The way in to the ring blocked by a body no neighbour explains (a dead robot): layer 3's straight line,
    or layer 4's radial pull. Slide round the target centre, on the side away from the body, while the radial
    way is blocked; then go straight toward the ring (without the ring's spreading term, which would pull the
    robot back in front of the body) for detour_hold s or until on the ring (docs/behaviour.md, 'Fault
    tolerance'). A robot already on the ring and pressed sideways into a body is left pinned there: the
    others spread evenly around it, and the metric counts only the living."""

    sign: int = 0  # +1 counter-clockwise round the target centre, -1 clockwise, 0 no detour
    until: float = -math.inf  # sim time the straight approach after a slide lasts until
    slides: int = 0  # detours started (diagnosis)
    body: tuple[float, float] | None = None  # world point of the body last seen in the way
    seen: float = -math.inf  # sim time it was last seen
    pass_sign: int = 0  # passing a body on the ring: +1 counter-clockwise, -1 clockwise, 0 not
    pass_angle: float = 0.0  # rad round the target centre of the body being passed
    pass_until: float = -math.inf  # sim time a pass is given up at
    passes: int = 0  # passes started (diagnosis)

    def wish(self, p: Perception, m: Memory, params: BehaviourParams, cx: float, cy: float, radial_err: float,
             prefer: float, speed: float) -> tuple[float, float] | None:
        """World velocity (vx, vy) while detouring, else None (the layer's own rule applies).

        radial_err = d - R; prefer: the tangential direction the layer would take anyway (its sign breaks a
        tie when the body is dead ahead)."""
        dx, dy = p.x - cx, p.y - cy
        d = math.hypot(dx, dy)
        if d < 1e-6 or abs(radial_err) < params.ring_tolerance:
            self.sign, self.until = 0, -math.inf
            return None
        ux, uy = -math.copysign(1.0, radial_err) * dx / d, -math.copysign(1.0, radial_err) * dy / d
        tx, ty = -dy / d, dx / d  # counter-clockwise tangent
        # hysteresis: under way, the body counts as in the way until it is a body radius past avoid_distance,
        # or the robot dithers between the slide and the pull that presses it back in (seen in kinematic runs)
        limit = params.avoid_distance + params.robot_radius if self.sign else None
        body = blocking_body(p, m, params, math.atan2(uy, ux), limit)
        if body is not None:
            self.body, self.seen = body, p.t
        elif self.sign and self.body is not None and p.t - self.seen < params.detour_hold:
            # kept for detour_hold s: turning, the robot's rays sweep past the body between two of them
            bx, by = self.body
            if (math.hypot(bx - p.x, by - p.y) - params.robot_radius < limit
                    and abs(wrap(math.atan2(by - p.y, bx - p.x) - math.atan2(uy, ux))) <= params.safety_cone):
                body = self.body
        if body is not None:
            if self.sign == 0:
                side = (body[0] - p.x) * tx + (body[1] - p.y) * ty
                lean = -side if abs(side) > 0.25 * params.robot_radius else prefer
                self.sign = 1 if lean >= 0.0 else -1
                self.slides += 1
            sx, sy = self.sign * tx, self.sign * ty
            if _way_shut(p, m, params, math.atan2(sy, sx)):
                self.sign = -self.sign  # the slide itself runs into something: the other way round
                sx, sy = -sx, -sy
            self.until = p.t + params.detour_hold
            return speed * sx, speed * sy
        if self.sign != 0 and p.t < self.until:
            s = min(speed, abs(radial_err))
            return s * ux, s * uy
        self.sign = 0
        return None

    def passing(self, p: Perception, m: Memory, params: BehaviourParams, cx: float, cy: float, R: float,
                e_t: float, wish: tuple[float, float], speed: float) -> tuple[float, float] | None:
        """On the ring, spreading into a body there that lies between the robot and the gap midpoint it is
        going to (a pocket between dead robots): pass it on an outer lane, then the ring rule takes it back in.
        A midpoint this side of the body is no pass: the robot stays pinned beside it, and the others spread
        evenly around it (the metric counts only the living)."""
        r = params.robot_radius
        dx, dy = p.x - cx, p.y - cy
        d, theta = math.hypot(dx, dy), math.atan2(dy, dx)
        clear = 2.0 * r + params.avoid_distance  # m, centre to centre, beside the body
        if self.pass_sign == 0:
            if abs(e_t) < 2.0 * r or math.hypot(*wish) < 1e-9:
                return None
            body = blocking_body(p, m, params, math.atan2(wish[1], wish[0]))
            if body is None:
                return None
            sign = 1 if e_t > 0 else -1
            angle = math.atan2(body[1] - cy, body[0] - cx)
            ahead = sign * wrap(angle - theta) * R  # m of arc from here to the body, along the way
            if ahead <= 0.0 or abs(e_t) < ahead + 2.0 * r:
                return None
            self.pass_sign, self.pass_angle, self.passes = sign, angle, self.passes + 1
            self.pass_until = p.t + (2.0 * clear + math.pi * clear) / speed  # out, round and a margin
        if self.pass_sign * wrap(self.pass_angle - theta) * R < -clear or p.t > self.pass_until:
            self.pass_sign = 0  # past it (or given up): the ring rule again
            return None
        v_r = -params.k_radial * (d - (R + clear))  # the outer lane, a body's clearance outside the ring
        v_t = self.pass_sign * speed
        c, s_ = dx / d, dy / d
        return v_r * c - v_t * s_, v_r * s_ + v_t * c


def _way_shut(p: Perception, m: Memory, params: BehaviourParams, heading: float) -> bool:
    """Anything (ray or heard robot) closer than stop_distance + a third of the slowing band along heading."""
    limit = params.stop_distance + (params.avoid_distance - params.stop_distance) / 3.0
    return any(c < limit and abs(wrap(p.yaw + a - heading)) <= params.safety_cone for a, c in obstacles(p, m, params))
