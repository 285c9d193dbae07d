"""Layer 2, guided search: PSO on the light (GuidedSearchLayer), and the trail walk (Stigmergy).

Stigmergic navigation: a robot with no better cue walks the shared pheromone trails.

The robot's own pheromone table on its own topological map is what it and its neighbours deposited
(core/trail.py: robots that reached the target lay pheromone on the loop-erased path they came by;
core/pheromone.py: evaporation, aging, limiting and smoothing). This module reads it:

  next place j from the current place i:  P_ij ~ tau_ij^alpha * eta_ij^beta      (core/aco.py)
  eta_ij = 1 / (max(w_ij + h(j) - h(i), 0) + spacing)   with h = straight distance to the goal place,
  eta_ij = 1 / w_ij                                        when no goal is known

The goal is the target estimate when the robot has one (chirps, its own probe), else the last place of
the latest trail it heard (a deposit's path ends at the target: the message says where the trail leads).

Arbitration (Controller.step, after the subsumption layers): the trail takes over from
  - layer 1 (wander) whenever a trail runs within trail_reach: no better cue;
  - layer 2 (light) and layer 3 (a called robot's straight line) only once the straight line is blocked,
    i.e. the robot has been pressed against an obstacle for trail_blocked s; it keeps to the trail until
    the trail has brought it one place spacing closer to the goal than where it was blocked (the leave
    rule of the Bug algorithms: a detour round a wall first leads away from the goal), or for trail_hold
    s at most; then the straight line gets a new try;
and never from layers 0, 4 and 5 (protection, the ring, self-assembly). The protection filter still
has the last word on the trail's command.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from collabots_ros.behaviour.gradient import LightSlope
from collabots_ros.behaviour.layers.shared import Memory
from collabots_ros.behaviour.layers.steering import Wish, steer, steer_heading
from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.behaviour.perception import Layer, Perception
from collabots_ros.core.aco import choose_next
from collabots_ros.core.pheromone import Deposit, PheromoneTable
from collabots_ros.core.pso import Particle, PSOParams, velocity_to_unicycle
from collabots_ros.core.topomap import TopologicalMap

__all__ = ["GuidedSearchLayer", "Stigmergy", "TrailCounters"]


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


# layers the trail may take over from (see the module docstring); wander always, 2 and 3 when blocked
WHEN_BLOCKED = (int(Layer.GUIDED), int(Layer.CONGREGATE))
# a waypoint counts as reached this close (x the map spacing): 0.5 cut the corners of a trail round a wall's
# end into the wall (trail_wall in the pybullet harness, 45 seeds: the slowest arrived at 73 sim s at 0.5, at 62 s at 0.3)
WAYPOINT_REACH = 0.3
BODY_SLACK = 0.08  # m beyond a heard robot's radius within which a ray hit is that robot (odometry noise, latency)


@dataclass
class TrailCounters:
    """What the trail did, for the robot's status and the experiment."""

    steps: int = 0  # places chosen by the choice rule
    joins: int = 0  # times a robot off any trail headed for the nearest one
    blocked: int = 0  # times a blocked straight line handed over to the trail
    relayed: int = 0  # deposits passed on to the own neighbours
    ignored: int = 0  # heard trails whose path names no place of the own map


class Stigmergy:
    """One robot's trail follower over its own topological map and pheromone table (both shared with the
    robot's Trail, which deposits on the same table)."""

    def __init__(self, params: BehaviourParams, topomap: TopologicalMap, table: PheromoneTable,
                 rng: np.random.Generator, spacing: float) -> None:
        if not (spacing > 0 and math.isfinite(spacing)):
            raise ValueError(f"spacing must be finite and > 0, got {spacing}")
        self.params, self.topomap, self.table, self.rng = params, topomap, table, rng
        self.spacing = float(spacing)
        self.heard_goal: int | None = None  # last place of the latest trail heard
        self.waypoint: int | None = None  # the place being driven to
        self.waypoint_since = 0.0
        self.recent: deque[int] = deque(maxlen=12)  # places just left: the walk does not turn back
        self.blocked_for = 0.0  # s pressed against an obstacle (decays while free)
        self.hold_until = -math.inf  # sim time until which a blocked robot keeps to the trail at most
        self.leave_within = math.inf  # ... or until it is this close to the goal (m; inf: no goal known)
        self.active = False  # the trail's command won this tick
        self.last_t = math.nan
        self.counters = TrailCounters()

    # ---- what the robot heard -------------------------------------------------------------------
    def heard(self, deposit: Deposit, path: list[int], relay_hops: int) -> Deposit | None:
        """A neighbour's deposit, already merged into the table: learn where it leads; return the copy to
        relay (aged one more hop), or None once it has been relayed trail_relay_hops times."""
        n = self.topomap.n_places
        if path and all(0 <= int(v) < n for v in path):
            self.heard_goal = int(path[-1])
        else:
            self.counters.ignored += 1
        if relay_hops >= self.params.trail_relay_hops:
            return None
        tp = self.table.params
        age = tp.agefactor if tp.aging else 1.0  # aging: one more hop on the way, s *= agefactor
        self.counters.relayed += 1
        return Deposit(deposit.deposit_id, self.table.owner, list(deposit.edges),
                       [a * age for a in deposit.amounts], deposit.hops + 1)

    # ---- reading the table ----------------------------------------------------------------------
    def trail_level(self) -> float:
        """tau above which a link is part of a trail."""
        return self.table.params.tau_min + self.params.trail_threshold

    def on_trail(self, place: int) -> bool:
        level = self.trail_level()
        return any(self.table.tau(place, j) > level for j in self.topomap.neighbours(place))

    def nearest_trail(self, x: float, y: float) -> int | None:
        """The nearest place on a trail within trail_reach (not one just left), or None."""
        level, best, best_d = self.trail_level(), None, self.params.trail_reach
        skip = set(self.recent)
        for (i, j), tau in self.table.as_dict().items():
            if tau <= level:
                continue
            for k in (i, j):
                if k in skip:
                    continue
                d = math.dist((x, y), self.topomap.position(k))
                if d <= best_d:
                    best, best_d = k, d
        return best

    def choose(self, here: int, goal: int | None) -> int | None:
        """The next place by the pheromone-heuristic rule (None at a dead end), among the trail's links of
        `here` when it has any that lead on: a link off the trail toward the goal runs into the walls the
        map does not have (with every link a candidate, a trail just above trail_level lost about one step
        in four to the straight line, and a walk that had been pushed back along it found its forward links
        among the places just left and took the straight line into the wall: trail runtime test, harness)."""
        prm = self.params
        h = unit = None
        if goal is not None:
            gx, gy = self.topomap.position(goal)
            h = lambda j: math.dist(self.topomap.position(j), (gx, gy))
            unit = self.spacing
        level = self.trail_level()
        links = [int(j) for j in self.topomap.neighbours(here)]
        trail = [j for j in links if j != here and self.table.tau(here, j) > level]
        back = set(self.recent) | {here}
        ahead = [j for j in trail if j not in back]
        if trail and not ahead:  # pushed back along the trail: its links were all walked just now
            self.recent.clear()
            ahead = trail
            back = {here}
        exclude = back | ({j for j in links if j not in ahead} if ahead else set())
        return choose_next(self.table, self.topomap, here, exclude, prm.trail_alpha,
                           prm.trail_beta, self.rng, h=h, unit=unit)

    # ---- arbitration ----------------------------------------------------------------------------
    def _pressed(self, p: Perception, m: Memory) -> bool:
        """An obstacle close ahead that no heard robot explains: the straight line is in the way. Rays see
        robot bodies too; a crowd round the target is not a wall (counted as one, robots congregating there
        were handed to the trail and walked off the call, out of chirp range: perimeter8 over the runtime)."""
        prm = self.params
        near = 2.0 * prm.avoid_distance + prm.robot_radius
        bodies = [(n.x + n.vx * (p.t - n.stamp), n.y + n.vy * (p.t - n.stamp)) for n in m.neighbours]
        explained = prm.robot_radius + BODY_SLACK
        for rng, ang in zip(p.ranges.tolist(), p.ray_angles.tolist()):
            if math.isfinite(rng) and rng < near and abs(ang) <= prm.safety_cone:
                hx, hy = p.x + rng * math.cos(p.yaw + ang), p.y + rng * math.sin(p.yaw + ang)
                if not any(math.hypot(hx - bx, hy - by) <= explained for bx, by in bodies):
                    return True
        return False

    def propose(self, p: Perception, m: Memory, winner: int) -> Wish | None:
        """The trail's command when it takes over from layer `winner` this tick, else None."""
        prm = self.params
        dt = 0.0 if math.isnan(self.last_t) else max(0.0, p.t - self.last_t)
        self.last_t = p.t
        self.active = False
        if self._pressed(p, m):
            self.blocked_for += dt
        else:
            self.blocked_for = max(0.0, self.blocked_for - 0.5 * dt)  # sliding along a wall is still blocked
        if not prm.trails:
            return None
        goal = self.heard_goal
        if m.target is not None:
            goal = self.topomap.nearest_place(m.target.x, m.target.y)
        to_goal = math.inf if goal is None else math.dist((p.x, p.y), self.topomap.position(goal))
        if winner in WHEN_BLOCKED and self.blocked_for >= prm.trail_blocked and p.t >= self.hold_until:
            self.hold_until = p.t + prm.trail_hold
            self.leave_within = to_goal - self.spacing
            self.blocked_for = 0.0
            self.counters.blocked += 1
        if p.t < self.hold_until and math.isfinite(self.leave_within) and to_goal <= self.leave_within:
            self.hold_until = -math.inf  # past the obstacle: nearer the goal than where it was blocked
        if not (winner == int(Layer.WANDER) or (winner in WHEN_BLOCKED and p.t < self.hold_until)):
            self.waypoint = None
            return None
        here = self.topomap.nearest_place(p.x, p.y)
        if goal is not None and here == goal:
            self.waypoint = None
            return None
        wish = self._drive(p, here, goal)
        self.active = wish is not None
        return wish

    def _drive(self, p: Perception, here: int, goal: int | None) -> Wish | None:
        prm = self.params
        if self.waypoint is not None:
            wx, wy = self.topomap.position(self.waypoint)
            late = p.t - self.waypoint_since > 2.0 * self.spacing / prm.trail_speed  # in an unmapped wall, or pushed off
            if math.hypot(wx - p.x, wy - p.y) < WAYPOINT_REACH * self.spacing or late:
                self.recent.append(self.waypoint)
                self.waypoint = None
        if self.waypoint is None:
            if self.on_trail(here):
                nxt = self.choose(here, goal)
                if nxt is None:
                    self.recent.clear()  # a dead end: the walk may turn back
                    return None
                self.counters.steps += 1
                self.recent.append(here)
            else:
                nxt = self.nearest_trail(p.x, p.y)
                if nxt is None:
                    return None
                self.counters.joins += 1
            self.waypoint, self.waypoint_since = nxt, p.t
        wx, wy = self.topomap.position(self.waypoint)
        ex, ey = wx - p.x, wy - p.y
        if math.hypot(ex, ey) < 1e-6:
            return steer(0.0, 0.0, p.yaw, prm)
        return steer_heading(math.atan2(ey, ex), prm.trail_speed, p.yaw, prm, align=0.8)
