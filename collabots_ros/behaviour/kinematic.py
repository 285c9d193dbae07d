"""A pure 2-D kinematic swarm world for fast end-to-end tests of the controller (no ROS, no pybullet).

It plays the roles of ARGoS' physics engine, sensors and communication medium: unicycle robots in a
square arena with disc obstacles, a target disc with a light source at its centre, ray proximity
sensors, range-limited RobotState and chirp delivery (one tick of latency). Controllers only ever
get a Perception; ground truth stays here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from collabots_ros.behaviour.controller import Controller
from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.behaviour.perception import Action, ChirpHeard, ChirpOut, Neighbour, Perception


@dataclass
class Disc:
    x: float
    y: float
    r: float


@dataclass
class WorldParams:
    dt: float = 0.1  # s, one control tick (10 Hz)
    arena_half: float = 2.5  # m, walls at +-arena_half
    comm_range: float = 2.5  # m, RobotState and chirps
    n_rays: int = 16
    range_max: float = 0.5  # m, from the robot centre
    odom_noise: float = 0.005  # m, per reading
    yaw_noise: float = 0.01  # rad, per reading
    light_noise: float = 0.01
    light_scale: float = 1.2  # m; light = 1 / (1 + (d / light_scale)^2)

    def validate(self) -> "WorldParams":
        for name in ("dt", "arena_half", "comm_range", "range_max", "light_scale"):
            if not getattr(self, name) > 0:
                raise ValueError(f"WorldParams.{name} must be > 0, got {getattr(self, name)}")
        if self.n_rays < 1:
            raise ValueError(f"WorldParams.n_rays must be >= 1, got {self.n_rays}")
        return self


def scatter(n: int, rng: np.random.Generator, half: float, radius: float, avoid: list[Disc]) -> np.ndarray:
    """n random non-overlapping poses (x, y, yaw) in the arena, away from the given discs."""
    poses: list[tuple[float, float, float]] = []
    while len(poses) < n:
        x, y = rng.uniform(-half + 2 * radius, half - 2 * radius, 2)
        if any(math.hypot(x - d.x, y - d.y) < d.r + 2 * radius for d in avoid):
            continue
        if any(math.hypot(x - px, y - py) < 3 * radius for px, py, _ in poses):
            continue
        poses.append((float(x), float(y), float(rng.uniform(-math.pi, math.pi))))
    return np.array(poses)


@dataclass
class KinematicSwarm:
    starts: np.ndarray  # (N, 3) true poses x, y, yaw
    target: Disc
    params: BehaviourParams = field(default_factory=BehaviourParams)
    world: WorldParams = field(default_factory=WorldParams)
    obstacles: list[Disc] = field(default_factory=list)
    seed: int = 0

    def __post_init__(self) -> None:
        self.world.validate()
        self.rng = np.random.default_rng(self.seed)
        n = len(self.starts)
        self.pose = np.array(self.starts, dtype=float).reshape(n, 3)
        self.vel = np.zeros((n, 2))
        self.alive = np.ones(n, dtype=bool)
        self.t = 0.0
        self.controllers = [
            Controller(i, self.params, np.random.default_rng([self.seed, i])) for i in range(n)
        ]
        self.heard: list[dict[int, Neighbour]] = [{} for _ in range(n)]
        self.outbox_states: list[Neighbour | None] = [None] * n
        self.outbox_chirps: list[tuple[int, float, float, list[ChirpOut]]] = []
        self.actions: list[Action | None] = [None] * n
        self.first_called = np.full(n, math.nan)  # time a robot first knew a target (from chirps or probe)
        angles = np.linspace(-math.pi, math.pi, self.world.n_rays, endpoint=False)
        self.ray_angles = angles

    # --- sensors -------------------------------------------------------------------------
    def _ranges(self) -> np.ndarray:
        """(N, n_rays) ray lengths from each robot centre to walls, obstacles and other robots."""
        w, r = self.world, self.params.robot_radius
        n = len(self.pose)
        yaw = self.pose[:, 2:3] + self.ray_angles[None, :]
        dx, dy = np.cos(yaw), np.sin(yaw)
        ox, oy = self.pose[:, 0:1], self.pose[:, 1:2]
        with np.errstate(divide="ignore", invalid="ignore"):
            tx = np.where(dx > 0, (w.arena_half - ox) / dx, np.where(dx < 0, (-w.arena_half - ox) / dx, np.inf))
            ty = np.where(dy > 0, (w.arena_half - oy) / dy, np.where(dy < 0, (-w.arena_half - oy) / dy, np.inf))
        best = np.minimum(tx, ty)
        cx = np.concatenate([self.pose[:, 0], [d.x for d in self.obstacles]])
        cy = np.concatenate([self.pose[:, 1], [d.y for d in self.obstacles]])
        cr = np.concatenate([np.full(n, r), [d.r for d in self.obstacles]])
        present = np.concatenate([self.alive, np.ones(len(self.obstacles), dtype=bool)])
        relx, rely = cx[None, :] - ox, cy[None, :] - oy  # (N, K)
        b = dx[:, :, None] * relx[:, None, :] + dy[:, :, None] * rely[:, None, :]  # (N, R, K)
        cc = (relx**2 + rely**2 - cr[None, :] ** 2)[:, None, :]
        disc = b * b - cc
        with np.errstate(invalid="ignore"):
            t = b - np.sqrt(disc)
        mask = (disc >= 0) & (t > 0) & present[None, None, :]
        mask[np.arange(n), :, np.arange(n)] = False  # not itself
        t = np.where(mask, t, np.inf).min(axis=2)
        return np.minimum(np.minimum(best, t), w.range_max)

    def _perceive(self, i: int, ranges: np.ndarray) -> Perception:
        w = self.world
        x, y, yaw = self.pose[i]
        d = math.hypot(x - self.target.x, y - self.target.y)
        light = 1.0 / (1.0 + (d / w.light_scale) ** 2) + w.light_noise * self.rng.standard_normal()
        noise = self.rng.standard_normal(3)
        chirps = [
            ChirpHeard(
                sender=s, origin=c.origin, kind=c.kind, x=sx, y=sy, target_x=c.target_x,
                target_y=c.target_y, target_radius=c.target_radius, strength=c.strength, hops=c.hops,
                seq=c.seq, stamp=self.t - w.dt,
            )
            for s, sx, sy, outs in self.outbox_chirps
            if s != i and self._in_range(s, i)
            for c in outs
        ]
        for j, st in enumerate(self.outbox_states):
            if st is not None and j != i and self._in_range(j, i):
                self.heard[i][j] = st
        return Perception(
            t=self.t, x=x + w.odom_noise * noise[0], y=y + w.odom_noise * noise[1],
            yaw=yaw + w.yaw_noise * noise[2], vx=self.vel[i, 0], vy=self.vel[i, 1],
            omega=0.0, ranges=ranges, ray_angles=self.ray_angles, range_max=w.range_max,
            light=light, on_target=d < self.target.r, neighbours=dict(self.heard[i]), chirps=chirps,
        )

    def _in_range(self, a: int, b: int) -> bool:
        if not (self.alive[a] and self.alive[b]):
            return False
        return math.hypot(*(self.pose[a, :2] - self.pose[b, :2])) <= self.world.comm_range

    # --- physics -------------------------------------------------------------------------
    def _free(self, i: int, x: float, y: float) -> bool:
        r, h = self.params.robot_radius, self.world.arena_half
        if abs(x) > h - r or abs(y) > h - r:
            return False
        for d in self.obstacles:
            if math.hypot(x - d.x, y - d.y) < d.r + r:
                return False
        for j in np.flatnonzero(self.alive):
            if j != i and math.hypot(x - self.pose[j, 0], y - self.pose[j, 1]) < 2 * r:
                return False
        return True

    def step(self) -> None:
        w = self.world
        ranges = self._ranges()
        percepts = {int(i): self._perceive(int(i), ranges[i]) for i in np.flatnonzero(self.alive)}
        self.outbox_chirps = []
        self.outbox_states = [None] * len(self.pose)
        for i, p in percepts.items():
            a = self.controllers[i].step(p)
            self.actions[i] = a
            if math.isnan(self.first_called[i]) and self.controllers[i].memory.target is not None:
                self.first_called[i] = self.t
            if a.chirps:
                self.outbox_chirps.append((i, p.x, p.y, a.chirps))
            s = a.state
            self.outbox_states[i] = Neighbour(
                robot_id=i, x=p.x, y=p.y, vx=p.vx, vy=p.vy, layer=a.layer, stamp=self.t,
                fitness=s.fitness, best_x=s.best_x, best_y=s.best_y, on_target=s.on_target,
                perimeter_angle=s.perimeter_angle, target_x=s.target_x, target_y=s.target_y,
                links=s.links, heading_vote=s.heading_vote,
            )
        for i, p in percepts.items():
            a = self.actions[i]
            x, y, yaw = self.pose[i]
            v = max(-self.params.max_speed, min(self.params.max_speed, a.v))
            om = max(-self.params.max_omega, min(self.params.max_omega, a.omega))
            nyaw = yaw + om * w.dt
            nx, ny = x + v * math.cos(yaw) * w.dt, y + v * math.sin(yaw) * w.dt
            if not self._free(i, nx, ny):
                nx, ny = x, y  # blocked: the body does not move
            self.vel[i] = ((nx - x) / w.dt, (ny - y) / w.dt)
            self.pose[i] = (nx, ny, math.atan2(math.sin(nyaw), math.cos(nyaw)))
        self.t += w.dt

    def run(self, until: float, stop=None) -> float:
        """Step until sim time ``until`` or until stop(self) is true; returns the sim time reached."""
        while self.t < until - 1e-9:
            self.step()
            if stop is not None and stop(self):
                break
        return self.t

    def remove(self, i: int) -> None:
        """Take robot i out of the world (it stops talking, its body disappears)."""
        self.alive[i] = False
        self.vel[i] = 0.0

    # --- ground-truth views for metrics ---------------------------------------------------
    def positions(self) -> np.ndarray:
        return self.pose[self.alive, :2].copy()

    def velocities(self) -> np.ndarray:
        return self.vel[self.alive].copy()

    def true_ring_radius(self) -> float:
        """The ring radius the swarm should form, computed from the true target radius."""
        p = self.params
        if p.perimeter_radius is not None:
            return p.perimeter_radius
        return self.target.r + p.robot_radius + p.ring_margin
