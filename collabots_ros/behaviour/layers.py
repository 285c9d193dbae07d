"""The subsumption layers. Each is a small object: propose(Perception, Memory) -> Wish | None.

A layer that returns a Wish speaks and suppresses every lower layer; None means "no opinion".
All layers run every tick (lower layers keep their state current while suppressed), and the
protection filter (layer 0) is applied last to whatever won.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from collabots_ros.behaviour.chirp import TargetEstimate
from collabots_ros.behaviour.gradient import LightSlope
from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.behaviour.perception import Layer, Neighbour, Perception
from collabots_ros.behaviour.perimeter import (
    ProbePhase,
    TargetProbe,
    ring_velocity,
    wrap,
)
from collabots_ros.core.pso import Particle, PSOParams, velocity_to_unicycle


@dataclass
class Wish:
    """A unicycle command a layer would like: forward speed (m/s) and turn rate (rad/s)."""

    v: float
    omega: float


@dataclass
class Memory:
    """The controller's small memory, shared read/write by the layers."""

    robot_id: int
    neighbours: list[Neighbour] = field(default_factory=list)  # fresh ones only
    target: TargetEstimate | None = None
    probe: TargetProbe | None = None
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


def ring_radius(target: TargetEstimate, params: BehaviourParams) -> float:
    """R = target_radius + robot_radius + ring_margin unless perimeter_radius is given."""
    if params.perimeter_radius is not None:
        return params.perimeter_radius
    return target.radius + params.robot_radius + params.ring_margin


def clamp(value: float, limit: float) -> float:
    """value limited to [-limit, limit]: the one turn-rate (and speed) clamp of controller and bodies."""
    return max(-limit, min(limit, value))


def steer(vx: float, vy: float, yaw: float, params: BehaviourParams, reverse: bool = True) -> Wish:
    """Unicycle command following a world-frame velocity wish (v = |u| cos(e), omega = k e)."""
    speed = math.hypot(vx, vy)
    if speed < 1e-9:
        return Wish(0.0, 0.0)
    err = wrap(math.atan2(vy, vx) - yaw)
    sign = 1.0
    if reverse and abs(err) > 0.5 * math.pi:  # backing up is cheaper than turning round
        err = wrap(err + math.pi)
        sign = -1.0
    v = sign * min(speed, params.max_speed) * max(math.cos(err), 0.0)
    return Wish(v, clamp(params.k_heading * err, params.max_omega))


MIN_TURN_RATE = 0.6  # rad/s; one 10 Hz tick turns 0.06 rad, inside the 0.1 rad alignment band


def steer_heading(
    heading: float, speed: float, yaw: float, params: BehaviourParams, align: float = math.pi
) -> Wish:
    """Drive forward along a heading; turn in place while the heading error exceeds ``align``."""
    if abs(wrap(heading - yaw)) > align:
        err = wrap(heading - yaw)
        # a floor on the turn rate: a body on rough ground does not turn at k e = 0.2 rad/s, and a
        # finder that never aligns within `align` never starts its leg (seen over the runtime)
        omega = math.copysign(max(abs(params.k_heading * err), MIN_TURN_RATE), err)
        return Wish(0.0, clamp(omega, params.max_omega))
    return steer(speed * math.cos(heading), speed * math.sin(heading), yaw, params, reverse=False)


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


@dataclass
class WanderLayer:
    """Layer 1: run-and-tumble random search with Levy-distributed run lengths (always speaks)."""

    params: BehaviourParams
    rng: np.random.Generator
    layer: int = Layer.WANDER
    heading: float = math.nan
    run_left: float = 0.0  # m
    last_t: float = math.nan

    def _tumble(self, base: float, spread: float) -> None:
        p = self.params
        self.heading = wrap(base + self.rng.uniform(-spread, spread))
        # Pareto run length: l = l_min * U^(-1/mu), capped
        u = max(self.rng.random(), 1e-12)
        self.run_left = min(p.wander_min_run * u ** (-1.0 / p.levy_mu), p.wander_max_run)

    def propose(self, p: Perception, m: Memory) -> Wish | None:
        prm = self.params
        dt = 0.0 if math.isnan(self.last_t) else max(0.0, p.t - self.last_t)
        self.last_t = p.t
        if math.isnan(self.heading):
            self._tumble(p.yaw, math.pi)
        self.run_left -= math.hypot(p.vx, p.vy) * dt
        blocked = any(
            abs(a) < prm.safety_cone and c < prm.avoid_distance for a, c in obstacles(p, m, prm)
        )
        if blocked and abs(wrap(self.heading - p.yaw)) < 0.5 * math.pi:
            self._tumble(p.yaw + math.pi, 0.5 * math.pi)  # new run away from the obstacle
        elif self.run_left <= 0.0:
            self._tumble(self.heading, math.pi)
        elif dt > 0:
            self.heading = wrap(self.heading + prm.wander_sigma * math.sqrt(dt) * self.rng.standard_normal())
        return steer_heading(self.heading, prm.wander_speed, p.yaw, prm)


@dataclass
class GuidedSearchLayer:
    """Layer 2: PSO on the light reading, plus the robot's own light slope and room for its neighbours.

    u = v_pso + grad_speed g/|g| + v_sep, then |u| clamped to [pso_min_speed, max_speed]
      v_pso: v <- w v + c1 r1 (p_best - x) + c2 r2 (n_best - x)  (collabots_ros.core.pso.Particle)
      g: ridge least-squares slope of the light under the robot's own last grad_window s (gradient.py);
         used when |g| > grad_min, so the particle holding the swarm best keeps climbing
      v_sep = k_separation sum_j (x - x_j)/d_j (1 - d_j/separation) over heard neighbours d_j < separation
         (bodies cannot share p_best: without it the swarm converges into a jammed cluster)
    Informative = (own light, own best or neighbours' best > light_threshold) and (the best seen
    improved within the last pso_patience seconds or the slope is significant); otherwise wander
    explores around it.
    """

    params: BehaviourParams
    rng: np.random.Generator
    layer: int = Layer.GUIDED
    pso_patience: float = 5.0
    particle: Particle | None = None
    gradient: LightSlope | None = None
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(2))
    last_update: float = -math.inf
    best_seen: float = -math.inf
    improved_at: float = -math.inf
    slope: np.ndarray | None = None

    def __post_init__(self) -> None:
        prm = self.params
        self.particle = Particle(
            dim=2, params=PSOParams(w=prm.pso_w, c1=prm.pso_c1, c2=prm.pso_c2, v_max=prm.pso_v_max),
            rng=self.rng, maximize=True,
        )
        # own samples only, ridge 0.01 m^2: runs shorter than ~0.1 m tell no slope
        self.gradient = LightSlope(window=prm.grad_window, ridge=0.01)

    def separation(self, p: Perception, m: Memory) -> np.ndarray:
        """v_sep = k_separation sum_j (x - x_j)/d_j (1 - d_j/separation), heard neighbours only."""
        prm = self.params
        out = np.zeros(2)
        for n in m.neighbours:
            dx, dy = p.x - n.x, p.y - n.y
            d = math.hypot(dx, dy)
            if d >= prm.separation:
                continue
            if d < 1e-6:
                dx, dy, d = math.cos(p.yaw + math.pi), math.sin(p.yaw + math.pi), 1e-6
            out += prm.k_separation * (1.0 - d / prm.separation) * np.array([dx, dy]) / d
        return out

    def propose(self, p: Perception, m: Memory) -> Wish | None:
        prm = self.params
        self.gradient.add(p.t, p.x, p.y, p.light)
        if p.t - self.last_update >= prm.pso_period:
            self.last_update = p.t
            self.velocity = np.asarray(
                self.particle.update(np.array([p.x, p.y]), float(p.light), m.n_best), dtype=float
            )
            g = self.gradient.estimate()
            self.slope = g if g is not None and float(np.hypot(*g)) > prm.grad_min else None
        best = self.particle.best[1] if self.particle.best is not None else -math.inf
        if m.n_best is not None:
            best = max(best, m.n_best[1])
        if best > self.best_seen:
            self.best_seen, self.improved_at = best, p.t
        informative = max(best, p.light) > prm.light_threshold
        if not informative or (p.t - self.improved_at > self.pso_patience and self.slope is None):
            return None
        vel = self.velocity.copy()
        if self.slope is not None:
            vel = vel + prm.grad_speed * self.slope / float(np.hypot(*self.slope))
        vel = vel + self.separation(p, m)
        speed = float(np.hypot(*vel))
        # a converged swarm (x = p_best ~ n_best) stalls; a body keeps exploring at pso_min_speed in
        # the direction it points, so passing robots keep moving the bests up the light gradient
        if speed < prm.pso_min_speed:
            if speed < 1e-9:
                a = self.rng.uniform(-math.pi, math.pi)
                vel = prm.pso_min_speed * np.array([math.cos(a), math.sin(a)])
            else:
                vel = vel * (prm.pso_min_speed / speed)
        v, omega = velocity_to_unicycle(vel, p.yaw, prm.max_speed, prm.max_omega, prm.k_heading)
        return Wish(float(v), float(omega))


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


@dataclass
class PerimeterLayer:
    """Layer 4: the finder's probe, then settling on the ring spread evenly among heard neighbours.

    Speaks while probing, and whenever the target is known and |d - R| < ring_capture. Settled
    (both errors within tolerance) means Wish(0, 0): the robot stops; it moves again only when an
    error exceeds settle_hysteresis x tolerance (e.g. a neighbour arrived or vanished).
    """

    params: BehaviourParams
    layer: int = Layer.PERIMETER

    def _probe(self, p: Perception, m: Memory) -> Wish | None:
        probe = m.probe
        was_on, m.was_on_target = m.was_on_target, p.on_target
        if probe is None:
            return None
        if m.target is not None:
            if probe.active:
                probe.abort()  # someone else's call arrived first: use it
            return None
        if probe.active and any(n.robot_id < m.robot_id and n.layer == int(Layer.PERIMETER) and n.on_target
                                and not math.isfinite(n.target_x) for n in m.neighbours):
            # two probers at once: the lower id goes on, the other makes room. A robot merely arriving on
            # the disc does not stop a probe under way (it waits, _wait): yielding to every lower id that
            # rolled in restarted the probe up to four times in a run, 60 sim s lost (runtime, perimeter8)
            probe.abort()
        if not probe.active:
            if not p.on_target or m.claimant is not None:
                probe.observe(p.x, p.y, p.on_target)
                return None
            if was_on:
                probe.start_inside(p.t, p.yaw)  # e.g. a call faded out while on the disc
            else:
                probe.start(p.t, p.x, p.y, p.yaw)  # this robot is a finder
        cmd = probe.update(p.t, p.x, p.y, p.on_target)
        if cmd is not None:
            # a leg pressing into a dead robot on the disc never ends: give it up after detour_hold s
            way = cmd[1] if cmd[0] == "heading" else math.atan2(probe.midpoint[1] - p.y, probe.midpoint[0] - p.x)
            retries = probe.retries
            probe.obstructed(p.t, p.x, p.y, p.on_target, blocking_body(p, m, self.params, way) is not None,
                             self.params.detour_hold)
            if probe.retries != retries:  # given up just now: the new leg's first command (or done, or idle)
                cmd = probe.update(p.t, p.x, p.y, p.on_target) if probe.active else None
        if cmd is None:
            if probe.phase == ProbePhase.DONE and probe.estimate is not None:
                cx, cy, r = probe.estimate
                m.target = TargetEstimate(cx, cy, r, p.t, committed=True)
            return None
        kind, heading = cmd
        if kind == "heading":
            # straight legs: turn in place until aligned, so the leg stays on its line
            return steer_heading(heading, self.params.probe_speed, p.yaw, self.params, align=0.1)
        mx, my = probe.midpoint
        ex, ey = mx - p.x, my - p.y
        dist = math.hypot(ex, ey)
        # a floor: a body does not creep at a few mm/s toward a point its noisy odometry jitters around
        s = max(min(self.params.probe_speed, dist), 0.3 * self.params.probe_speed)
        return steer(s * ex / dist, s * ey / dist, p.yaw, self.params, reverse=True)

    def propose(self, p: Perception, m: Memory) -> Wish | None:
        probing = self._probe(p, m)
        if probing is not None:
            m.on_ring, m.settled, m.perimeter_angle = False, False, math.nan
            return probing
        if m.target is None:
            m.on_ring, m.settled, m.perimeter_angle = False, False, math.nan
            return None
        prm = self.params
        R = ring_radius(m.target, prm)
        cx, cy = m.target.x, m.target.y
        dx, dy = p.x - cx, p.y - cy
        if abs(math.hypot(dx, dy) - R) >= prm.ring_capture:
            m.on_ring, m.settled, m.perimeter_angle = False, False, math.nan
            return None
        m.on_ring = True
        m.target.committed = True  # a robot on the ring is itself a caller
        m.perimeter_angle = math.atan2(dy, dx)
        others = [
            math.atan2(n.y - cy, n.x - cx)
            for n in m.neighbours
            if abs(math.hypot(n.x - cx, n.y - cy) - R) < prm.ring_capture
        ]
        vx, vy, e_r, e_t = ring_velocity(dx, dy, R, others, prm.k_radial, prm.k_tangential)
        speed = min(prm.congregate_speed, max(math.hypot(vx, vy), 0.5 * prm.congregate_speed))
        # the radial pull pressing into a body no neighbour explains (a dead robot): go round it first;
        # spreading into one on the ring with the gap midpoint beyond it: pass it
        slide = m.detour.passing(p, m, prm, cx, cy, R, e_t, (vx, vy), speed) if m.detour.pass_sign else None
        if slide is None:
            slide = m.detour.wish(p, m, prm, cx, cy, e_r, e_t, speed)
        if slide is None:
            slide = m.detour.passing(p, m, prm, cx, cy, R, e_t, (vx, vy), speed)
        if slide is not None:
            m.settled = False
            # forward only: a slide at right angles to the heading flips between forward and reverse every tick
            return steer(*slide, p.yaw, prm, reverse=False)
        slack = prm.settle_hysteresis if m.settled else 1.0
        m.settled = abs(e_r) < slack * prm.ring_tolerance and abs(e_t) < slack * prm.tangential_tolerance
        if m.settled:
            return Wish(0.0, 0.0)
        return steer(vx, vy, p.yaw, prm, reverse=True)


@dataclass
class AssemblyLayer:
    """Layer 5 when self-assembly is off (robot parameter assembly:=false): it never speaks.

    The self-assembly layer itself is behaviour.assembly.SelfAssembly, given as Controller(..., assembly=...).
    """

    params: BehaviourParams
    layer: int = Layer.ASSEMBLY

    def propose(self, p: Perception, m: Memory) -> Wish | None:
        return None


def arbitrate(wishes: list[tuple[int, Wish | None]]) -> tuple[int, Wish]:
    """Subsumption: the highest layer that speaks wins; nobody speaking means stand still (layer 0)."""
    best_layer, best = int(Layer.AVOID), Wish(0.0, 0.0)
    top = -1
    for layer, wish in wishes:
        if wish is not None and layer > top:
            top, best_layer, best = layer, int(layer), wish
    return best_layer, best
