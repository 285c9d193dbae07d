"""A pure 2-D kinematic physics backend of the simulation loop (sim.loop), for fast end-to-end tests of
the controller (no ROS, no pybullet).

Unicycle robots in a square arena with disc obstacles, a target disc with a light source at its centre,
ray proximity sensors from the body centre, noisy odometry and light, a ground sensor for the disc; a
blocked body does not move. Delivery of RobotState and chirps is the loop's Medium; controllers only
ever get a Perception; ground truth stays here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from collabots_ros.behaviour.chirp import TargetEstimate
from collabots_ros.behaviour.controller import Controller
from collabots_ros.behaviour.layers.steering import clamp, ring_radius
from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.behaviour.perception import Action, Perception
from collabots_ros.sim import SimError
from collabots_ros.sim.loop import SimLoop

__all__ = ["Disc", "KinematicParams", "KinematicSwarm", "KinematicWorld", "scatter"]


@dataclass
class Disc:
    x: float
    y: float
    r: float
    light: float = 1.0  # a target's light intensity


# m, RobotState and chirps in this backend: not the robot node's comm_range (specs/robot.py) but the range the
# kinematic end-to-end tests were measured with (half the side of their 5 m arena)
KINEMATIC_COMM_RANGE = 2.5


@dataclass
class KinematicParams:
    """The kinematic world's constants (control tick, arena, radio, rays, noise); the pybullet body
    constants are sim.physics.WorldParams."""

    dt: float = 0.1  # s, one control tick (10 Hz)
    arena_half: float = 2.5  # m, walls at +-arena_half
    comm_range: float = KINEMATIC_COMM_RANGE  # m, RobotState and chirps (see KINEMATIC_COMM_RANGE)
    n_rays: int = 16
    range_max: float = 0.5  # m, from the robot centre
    odom_noise: float = 0.005  # m, per reading
    yaw_noise: float = 0.01  # rad, per reading
    light_noise: float = 0.01
    light_scale: float = 1.2  # m; light = 1 / (1 + (d / light_scale)^2)

    def validate(self) -> KinematicParams:
        for name in ("dt", "arena_half", "comm_range", "range_max", "light_scale"):
            if not getattr(self, name) > 0:
                raise SimError(f"KinematicParams.{name} must be > 0, got {getattr(self, name)}")
        if self.n_rays < 1:
            raise SimError(f"KinematicParams.n_rays must be >= 1, got {self.n_rays}")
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


class KinematicWorld:
    """The bodies, their sensors and actuators: a Physics backend of sim.loop.SimLoop."""

    def __init__(self, starts: np.ndarray, target: Disc, world: KinematicParams, obstacles: list[Disc],
                 robot_radius: float, max_speed: float, max_omega: float, rng: np.random.Generator,
                 more_targets: list[Disc] = ()) -> None:
        """more_targets: further target discs; the light read is the strongest one's (as the pybullet world's),
        the ground sensor reads any of them."""
        self.world = world.validate()
        self.target, self.obstacles, self.rng = target, obstacles, rng
        self.more_targets = list(more_targets)
        self.radius, self.max_speed, self.max_omega = robot_radius, max_speed, max_omega
        n = len(starts)
        self.pose = np.array(starts, dtype=float).reshape(n, 3)
        self.vel = np.zeros((n, 2))
        self.cmd = np.zeros((n, 2))
        self.alive = np.ones(n, dtype=bool)
        self.t = 0.0
        self.ray_angles = np.linspace(-math.pi, math.pi, world.n_rays, endpoint=False)

    def robot_ids(self) -> list[int]:
        return [int(i) for i in np.flatnonzero(self.alive)]

    # --- sensors -------------------------------------------------------------------------
    def _ranges(self) -> np.ndarray:
        """(N, n_rays) ray lengths from each robot centre to walls, obstacles and other robots."""
        w, r = self.world, self.radius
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

    def sense(self, ids: list[int]) -> list[Perception]:
        w, ranges = self.world, self._ranges()
        out = []
        for i in ids:
            x, y, yaw = self.pose[i]
            d = math.hypot(x - self.target.x, y - self.target.y)
            lit = self.target.light / (1.0 + (d / w.light_scale) ** 2)
            on = d < self.target.r
            for t in self.more_targets:
                dt = math.hypot(x - t.x, y - t.y)
                lit, on = max(lit, t.light / (1.0 + (dt / w.light_scale) ** 2)), on or dt < t.r
            light = lit + w.light_noise * self.rng.standard_normal()
            noise = self.rng.standard_normal(3)
            out.append(Perception(
                t=self.t, x=x + w.odom_noise * noise[0], y=y + w.odom_noise * noise[1],
                yaw=yaw + w.yaw_noise * noise[2], vx=self.vel[i, 0], vy=self.vel[i, 1],
                omega=0.0, ranges=ranges[i], ray_angles=self.ray_angles, range_max=w.range_max,
                light=light, on_target=on))
        return out

    def where(self, ids: list[int]) -> dict[int, tuple[float, float]]:
        return {i: (float(self.pose[i, 0]), float(self.pose[i, 1])) for i in ids}

    # --- actuators and physics -------------------------------------------------------------
    def actuate(self, robot_id: int, v: float, omega: float) -> None:
        self.cmd[robot_id] = (clamp(v, self.max_speed), clamp(omega, self.max_omega))

    def link(self, a: int, b: int, attach: bool, hinge: bool = False) -> bool:
        return False  # kinematic bodies have no links

    def _free(self, i: int, x: float, y: float) -> bool:
        r, h = self.radius, self.world.arena_half
        if abs(x) > h - r or abs(y) > h - r:
            return False
        for d in self.obstacles:
            if math.hypot(x - d.x, y - d.y) < d.r + r:
                return False
        for j in np.flatnonzero(self.alive):
            if j != i and math.hypot(x - self.pose[j, 0], y - self.pose[j, 1]) < 2 * r:
                return False
        return True

    def advance(self) -> None:
        dt = self.world.dt
        for i in self.robot_ids():
            v, om = self.cmd[i]
            x, y, yaw = self.pose[i]
            nyaw = yaw + om * dt
            nx, ny = x + v * math.cos(yaw) * dt, y + v * math.sin(yaw) * dt
            if not self._free(i, nx, ny):
                nx, ny = x, y  # blocked: the body does not move
            self.vel[i] = ((nx - x) / dt, (ny - y) / dt)
            self.pose[i] = (nx, ny, math.atan2(math.sin(nyaw), math.cos(nyaw)))
        self.t += dt

    def remove(self, i: int) -> None:
        self.alive[i] = False
        self.vel[i] = 0.0
        self.cmd[i] = 0.0


@dataclass
class KinematicSwarm:
    """N robots, each with the real Controller, in the kinematic world, stepped by sim.loop.SimLoop."""

    starts: np.ndarray  # (N, 3) true poses x, y, yaw
    target: Disc
    params: BehaviourParams = field(default_factory=BehaviourParams)
    world: KinematicParams = field(default_factory=KinematicParams)
    obstacles: list[Disc] = field(default_factory=list)
    seed: int = 0

    def __post_init__(self) -> None:
        n = len(self.starts)
        p = self.params
        self.bodies = KinematicWorld(self.starts, self.target, self.world, self.obstacles, p.robot_radius,
                                     p.max_speed, p.max_omega, np.random.default_rng(self.seed))
        self.controllers = [Controller(i, p, np.random.default_rng([self.seed, i])) for i in range(n)]
        self.loop = SimLoop(self.bodies, dict(enumerate(self.controllers)), self.world.comm_range)
        self.first_called = np.full(n, math.nan)  # time a robot first knew a target (from chirps or probe)

    @property
    def t(self) -> float:
        return self.bodies.t

    @property
    def actions(self) -> list[Action | None]:
        return [self.loop.actions.get(i) for i in range(len(self.controllers))]

    def step(self) -> None:
        t = self.t
        self.loop.step()
        for i in self.loop.controllers:
            if math.isnan(self.first_called[i]) and self.controllers[i].memory.target is not None:
                self.first_called[i] = t

    def run(self, until: float, stop=None) -> float:
        """Step until sim time ``until`` or until stop(self) is true; returns the sim time reached."""
        while self.t < until - 1e-9:
            self.step()
            if stop is not None and stop(self):
                break
        return self.t

    def remove(self, i: int) -> None:
        """Take robot i out of the world (it stops talking, its body disappears)."""
        self.loop.remove(i)
        self.bodies.remove(i)

    def stop(self, i: int) -> None:
        """Robot i's controller stops (its node died) but its body stays where it is, an obstacle to the others'
        rays and bodies that no message explains, as a killed robot's body in the pybullet world."""
        self.loop.remove(i)
        self.bodies.actuate(i, 0.0, 0.0)

    # --- ground-truth views for metrics ---------------------------------------------------
    def running(self) -> list[int]:
        """Robots whose controller runs (removed and stopped ones excluded)."""
        return sorted(self.loop.controllers)

    def positions(self) -> np.ndarray:
        return self.bodies.pose[self.bodies.alive, :2].copy()

    def velocities(self) -> np.ndarray:
        return self.bodies.vel[self.bodies.alive].copy()

    def true_ring_radius(self) -> float:
        """The ring radius the swarm should form, computed from the true target radius."""
        return ring_radius(TargetEstimate(self.target.x, self.target.y, self.target.r, 0.0), self.params)
