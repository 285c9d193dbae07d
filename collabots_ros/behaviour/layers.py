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
from collabots_ros.behaviour.perimeter import ProbePhase, TargetProbe, ring_velocity, wrap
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
