"""The kinematic physics backend of the world node (`physics: kinematic`): the World's interface and sensors
over level discs, in numpy, for very large swarms (docs/simulation.md, "The kinematic backend").

Each robot is a disc of robot_radius that keeps level. Its wheel speeds follow the command through the
same limits as the pybullet body's drive: the reference is rate-limited by max_accel and max_alpha, the
motors follow it with time constant motor_tau, and a command older than cmd_timeout brakes to rest. The
discs move in sub-steps of about 1/30 s. After each sub-step, contacts are resolved by moving the bodies
out of each other, the walls and the obstacles. A blocked body stops; its wheels do not. The velocity a
robot's odometry reports is its real motion. Rough floors set each body's height (the heightfield
sim.terrain builds, sampled bilinearly), not its tilt. Closings (scenario events) stand up at their time.
Difficult zones and self-assembly links need rigid bodies, so sim.backends refuses them.

The sensors are the World's (sim.world_sensors: the same formulas and noise, the same draws from the same
generator), with the proximity rays cast against discs, boxes, cylinders and walls here and a floor without
drops for the cliff sensor.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Self

import numpy as np

from collabots_ros.sim import SimError, sensors
from collabots_ros.sim.backends import refusal
from collabots_ros.sim.commands import WorldCommands, check_spacing, start_yaws
from collabots_ros.sim.physics import _States
from collabots_ros.sim.scenario import Obstacle, Scenario
from collabots_ros.sim.terrain import heightfield
from collabots_ros.sim.world_params import WorldParams
from collabots_ros.sim.world_sensors import WorldSensors

__all__ = ["FlatWorld", "close_pairs"]

SUB_STEP = 1.0 / 30.0  # s, about: the motion's own step, a whole number of time_steps
CONTACT_PASSES = 16  # body-body separation passes per sub-step at most: a crowd of 60 pressed against a pillar
# keeps 7.6 mm of overlap after 4, 3.5 mm after 10, 0.4 mm after 16 (Jacobi passes: each moves both discs of a
# pair half the way); a sparse swarm stops after one or two
CONTACT_SLOP = 0.0005  # m of overlap left alone (pybullet's contacts sink a little too)


def close_pairs(xy: np.ndarray, d: float) -> tuple[np.ndarray, np.ndarray]:
    """Every pair (i < j) of the points xy (n, 2) closer than d, found through a grid of cells of side d."""
    n = len(xy)
    if n < 2:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    cell = np.floor(xy / d).astype(np.int64)
    cell -= cell.min(axis=0) - 1
    span = int(cell[:, 1].max()) + 2
    key = cell[:, 0] * span + cell[:, 1]
    order = np.argsort(key, kind="stable")
    sorted_keys = key[order]
    ii, jj = [], []
    for dx, dy in ((0, 0), (1, -1), (1, 0), (1, 1), (0, 1)):  # half the neighbourhood: each pair once
        other = key + dx * span + dy
        lo = np.searchsorted(sorted_keys, other, "left")
        cnt = np.searchsorted(sorted_keys, other, "right") - lo
        total = int(cnt.sum())
        if total == 0:
            continue
        i = np.repeat(np.arange(n), cnt)
        within = np.arange(total) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        j = order[np.repeat(lo, cnt) + within]
        keep = i < j if (dx, dy) == (0, 0) else np.ones(total, dtype=bool)
        ii.append(i[keep])
        jj.append(j[keep])
    if not ii:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    i, j = np.concatenate(ii), np.concatenate(jj)
    near = np.sum((xy[i] - xy[j]) ** 2, axis=1) < d * d
    lo_, hi_ = np.minimum(i[near], j[near]), np.maximum(i[near], j[near])
    return lo_, hi_


@dataclass
class FlatGate:
    """A closing (scenario.events) of the kinematic world: its obstacle counts from time `at` on."""

    at: float
    index: int  # into the world's obstacles
    active: np.ndarray  # the world's mask of standing obstacles
    closed: bool = False

    def update(self, t: float) -> bool:
        if self.closed or t < self.at:
            return False
        self.active[self.index] = True
        self.closed = True
        return True


class FlatWorld(WorldCommands, WorldSensors):
    """The scenario's robots as level discs; the interface of sim.physics.World (what the world node calls)."""

    def __init__(self, scenario: Scenario, params: WorldParams | None = None) -> None:
        if reason := refusal("kinematic", scenario):
            raise SimError(reason)
        self.scenario = scenario
        self.params = pr = params if params is not None else WorldParams()
        check_spacing(scenario, pr)
        n = scenario.robots.count
        self._init_commands(n)
        self.ray_angles: np.ndarray = sensors.ray_angles(int(pr.proximity_rays))
        self._per_sub = max(1, round(SUB_STEP / pr.time_step))
        self._pos = np.full((n, 2), np.nan)
        self._yaw = np.full(n, np.nan)
        self._vel = np.zeros((n, 2))  # the bodies' real motion over the last sub-step, world frame
        self._v = np.zeros(n)  # wheel speeds: forward, yaw rate
        self._w = np.zeros(n)
        self._v_ref = np.zeros(n)
        self._w_ref = np.zeros(n)
        obstacles = list(scenario.terrain.obstacles) + [e.obstacle for e in scenario.events]
        self._active = np.array([True] * len(scenario.terrain.obstacles) + [False] * len(scenario.events))
        self.gates = [FlatGate(e.at, len(scenario.terrain.obstacles) + k, self._active)
                      for k, e in enumerate(scenario.events)]
        self._boxes = [(k, o) for k, o in enumerate(obstacles) if o.shape == "box"]
        self._cylinders = [(k, o) for k, o in enumerate(obstacles) if o.shape == "cylinder"]
        self._heights, self._cell = None, (1.0, 1.0)
        if scenario.terrain.roughness > 0:
            self._heights, cx, cy = heightfield(scenario)
            self._cell = (cx, cy)
        self._spawned = False
        self._cache: _States | None = None

    # -- robots ----------------------------------------------------------------------------------
    def ground_height(self, x: float, y: float) -> float:
        return float(self._floor(np.array([[x, y]]))[0])

    def _floor(self, xy: np.ndarray) -> np.ndarray:
        """The floor's height under each point (bilinear in the heightfield; 0 when flat)."""
        if self._heights is None:
            return np.zeros(len(xy))
        h = self._heights
        fx, fy = xy[:, 0] / self._cell[0], xy[:, 1] / self._cell[1]
        i = np.clip(np.floor(fx).astype(int), 0, h.shape[1] - 2)
        j = np.clip(np.floor(fy).astype(int), 0, h.shape[0] - 2)
        u, v = np.clip(fx - i, 0.0, 1.0), np.clip(fy - j, 0.0, 1.0)
        return ((1 - u) * (1 - v) * h[j, i] + u * (1 - v) * h[j, i + 1]
                + (1 - u) * v * h[j + 1, i] + u * v * h[j + 1, i + 1])

    def spawn_robots(self, yaws: list[float] | np.ndarray | None = None) -> list[int]:
        """The scenario's robots at their start positions, ids 0..count-1 (headings as World.spawn_robots)."""
        if self._spawned:
            raise SimError("spawn_robots: robots already spawned")
        pts = self.scenario.start_positions()
        self._pos[:] = np.asarray(pts, dtype=float).reshape(-1, 2)
        self._yaw[:] = start_yaws(self.scenario, len(pts), yaws)
        self._alive[:] = True
        self._spawned = True
        self._cache = None
        return list(range(len(pts)))

    def _check(self, robot_id: int) -> int:
        return self._live(robot_id)

    def remove_robot(self, robot_id: int) -> None:
        """The robot disappears (its node is gone for good)."""
        rid = self._check(robot_id)
        self._alive[rid] = False
        self._pos[rid], self._yaw[rid] = np.nan, np.nan
        self._vel[rid] = 0.0
        self._cache = None

    # -- stepping --------------------------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        """Advance n time_steps; the bodies move once every whole sub-step that ends within them."""
        if n < 0:
            raise SimError(f"step: n must be >= 0 (got {n})")
        k, end = self._per_sub, self._steps + int(n)
        while (self._steps // k + 1) * k <= end:
            self._steps = (self._steps // k + 1) * k
            self._move(k * self.params.time_step)
        self._steps = end
        self._cache = None

    def _move(self, dt: float) -> None:
        ids = np.flatnonzero(self._alive)
        if len(ids) == 0:
            return
        pr = self.params
        v_target, w_target = self._fresh_targets(ids)
        self._v_ref[ids] += np.clip(v_target - self._v_ref[ids], -pr.max_accel * dt, pr.max_accel * dt)
        self._w_ref[ids] += np.clip(w_target - self._w_ref[ids], -pr.max_alpha * dt, pr.max_alpha * dt)
        follow = 1.0 - math.exp(-dt / pr.motor_tau)
        self._v[ids] += follow * (self._v_ref[ids] - self._v[ids])
        self._w[ids] += follow * (self._w_ref[ids] - self._w[ids])
        yaw = self._yaw[ids]
        mid = yaw + 0.5 * self._w[ids] * dt
        old = self._pos[ids]
        new = old + (self._v[ids] * dt)[:, None] * np.column_stack([np.cos(mid), np.sin(mid)])
        new = self._separate(new)
        self._pos[ids] = new
        self._yaw[ids] = np.arctan2(np.sin(yaw + self._w[ids] * dt), np.cos(yaw + self._w[ids] * dt))
        self._vel[ids] = (new - old) / dt

    def _separate(self, xy: np.ndarray) -> np.ndarray:
        """Move overlapping discs apart (half the overlap each, a few passes), then out of the static world."""
        r = self.params.robot_radius
        for _ in range(CONTACT_PASSES):
            i, j = close_pairs(xy, 2 * r)
            if len(i) == 0:
                break
            d = xy[j] - xy[i]
            dist = np.hypot(d[:, 0], d[:, 1])
            if dist.min() > 2 * r - CONTACT_SLOP:
                break
            same = dist < 1e-9  # coincident centres: apart along x, by index
            d[same], dist[same] = (1.0, 0.0), 1.0
            push = (d / dist[:, None]) * ((2 * r - np.where(same, 0.0, dist)) / 2)[:, None]
            moved = np.zeros_like(xy)
            np.add.at(moved, i, -push)
            np.add.at(moved, j, push)
            xy = self._out_of_static(xy + moved)
        return self._out_of_static(xy)

    def _out_of_static(self, xy: np.ndarray) -> np.ndarray:
        r, a = self.params.robot_radius, self.scenario.arena
        for k, ob in self._cylinders:
            if self._active[k]:
                xy = _out_of_disc(xy, np.asarray(ob.center), ob.radius + r)
        for k, ob in self._boxes:
            if self._active[k]:
                xy = _out_of_box(xy, ob, r)
        xy[:, 0] = np.clip(xy[:, 0], r, a.width - r)
        xy[:, 1] = np.clip(xy[:, 1], r, a.height - r)
        return xy

    # -- the state the sensors read (sim.world_sensors) ---------------------------------------------
    def _states(self) -> _States:
        if self._cache is not None and self._cache.step == self._steps:
            return self._cache
        n, pr = len(self._alive), self.params
        ids = np.flatnonzero(self._alive)
        pos, quat = np.full((n, 3), np.nan), np.full((n, 4), np.nan)
        lin, ang, rot = np.full((n, 3), np.nan), np.full((n, 3), np.nan), np.full((n, 3, 3), np.nan)
        yaw = self._yaw[ids]
        c, s = np.cos(yaw), np.sin(yaw)
        pos[ids, :2] = self._pos[ids]
        pos[ids, 2] = self._floor(self._pos[ids]) + pr.robot_height / 2
        quat[ids] = np.column_stack([np.zeros(len(ids)), np.zeros(len(ids)), np.sin(yaw / 2), np.cos(yaw / 2)])
        rot[ids] = 0.0
        rot[ids, 0, 0], rot[ids, 0, 1], rot[ids, 1, 0], rot[ids, 1, 1], rot[ids, 2, 2] = c, -s, s, c, 1.0
        lin[ids] = 0.0
        lin[ids, :2] = self._vel[ids]
        ang[ids] = 0.0
        ang[ids, 2] = self._w[ids]
        self._cache = _States(self._steps, pos, quat, rot, lin, ang)
        return self._cache

    def ground_truth(self, robot_id: int) -> tuple[float, float, float, float, float, float]:
        """(x, y, yaw, vx, vy, omega) in the world frame; never for a robot's controller."""
        rid = self._check(robot_id)
        return tuple(float(v) for v in self.ground_truth_all()[rid])  # type: ignore[return-value]

    def ground_truth_all(self) -> np.ndarray:
        """(count, 6) rows of ground_truth by robot id; NaN rows for removed robots."""
        st = self._states()
        return np.column_stack([st.pos[:, 0], st.pos[:, 1], self._yaw, st.lin[:, 0], st.lin[:, 1], st.ang[:, 2]])

    def position3(self, robot_id: int) -> np.ndarray:
        return self._states().pos[self._check(robot_id)].copy()

    def proximity_many(self, robot_ids: list[int] | np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(len(ids), proximity_rays) ranges from the body's edge: the first disc, obstacle or wall each ray meets."""
        pr = self.params
        ids = self._ids(robot_ids)
        k = len(self.ray_angles)
        if len(ids) == 0:
            return np.zeros((0, k))
        start_r, reach = pr.robot_radius + sensors.RAY_OFFSET, pr.proximity_range
        heading = self._yaw[ids][:, None] + self.ray_angles[None, :]
        u = np.stack([np.cos(heading), np.sin(heading)], axis=2)  # (m, k, 2)
        o = self._pos[ids][:, None, :] + start_r * u
        t = np.full((len(ids), k), reach)
        a = self.scenario.arena
        with np.errstate(divide="ignore", invalid="ignore"):
            for axis, size in ((0, a.width), (1, a.height)):
                ux = u[:, :, axis]
                wall = np.where(ux > 0, (size - o[:, :, axis]) / ux, np.where(ux < 0, -o[:, :, axis] / ux, np.inf))
                t = np.minimum(t, np.maximum(wall, 0.0))
        for kk, ob in self._cylinders:
            if self._active[kk]:
                t = np.minimum(t, _ray_disc(o, u, np.asarray(ob.center, dtype=float)[None, None, :], ob.radius))
        for kk, ob in self._boxes:
            if self._active[kk]:
                t = np.minimum(t, _ray_box(o, u, ob))
        # other robots: only those whose disc a ray of this one can reach
        live = np.flatnonzero(self._alive)
        row_of = np.full(len(self._alive), -1)
        row_of[ids] = np.arange(len(ids))
        i, j = close_pairs(self._pos[live], 2 * pr.robot_radius + sensors.RAY_OFFSET + reach)
        src, dst = np.concatenate([live[i], live[j]]), np.concatenate([live[j], live[i]])
        keep = row_of[src] >= 0
        src, dst = row_of[src[keep]], dst[keep]
        if len(src):
            hit = _ray_disc(o[src], u[src], self._pos[dst][:, None, :], pr.robot_radius)
            np.minimum.at(t, src, hit)
        ranges = np.clip(t, 0.0, reach).reshape(-1)
        out = sensors.noisy_ranges(ranges, pr.proximity_noise, reach, rng)
        return out.reshape(len(ids), k)

    def cliff_many(self, robot_ids: list[int] | np.ndarray) -> np.ndarray:
        """No drops: the kinematic floor has no gaps (they are refused)."""
        return np.zeros(len(self._ids(robot_ids)))

    # -- self-assembly: needs rigid bodies ---------------------------------------------------------
    def contact_range(self) -> float:
        return 2 * self.params.robot_radius + self.params.attach_tolerance

    def attach(self, a: int, b: int, hinge: bool = False) -> tuple[bool, str]:
        return False, "self-assembly links need physics pybullet (this world is kinematic)"

    def detach(self, a: int, b: int) -> bool:
        return False

    def links(self) -> set[tuple[int, int]]:
        return set()

    # -- lifetime --------------------------------------------------------------------------------
    def close(self) -> None:
        pass

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _out_of_disc(xy: np.ndarray, center: np.ndarray, reach: float) -> np.ndarray:
    d = xy - center
    dist = np.hypot(d[:, 0], d[:, 1])
    inside = dist < reach
    if inside.any():
        dist_in = np.maximum(dist[inside], 1e-9)
        xy[inside] = center + d[inside] / dist_in[:, None] * reach
    return xy


def _out_of_box(xy: np.ndarray, ob: Obstacle, r: float) -> np.ndarray:
    """Discs of radius r moved out of an axis-aligned box: to r from its nearest point, or out through
    its nearest face when the centre is inside."""
    assert ob.size is not None
    cx, cy = ob.center
    hx, hy = ob.size[0] / 2, ob.size[1] / 2
    q = np.column_stack([np.clip(xy[:, 0], cx - hx, cx + hx), np.clip(xy[:, 1], cy - hy, cy + hy)])
    d = xy - q
    dist = np.hypot(d[:, 0], d[:, 1])
    touch = (dist < r) & (dist > 1e-9)
    xy[touch] = q[touch] + d[touch] / dist[touch, None] * r
    inside = dist <= 1e-9
    if inside.any():
        p = xy[inside]
        gaps = np.column_stack([p[:, 0] - (cx - hx), (cx + hx) - p[:, 0], p[:, 1] - (cy - hy), (cy + hy) - p[:, 1]])
        face = np.argmin(gaps, axis=1)
        p[face == 0, 0] = cx - hx - r
        p[face == 1, 0] = cx + hx + r
        p[face == 2, 1] = cy - hy - r
        p[face == 3, 1] = cy + hy + r
        xy[inside] = p
    return xy


def _ray_disc(o: np.ndarray, u: np.ndarray, c: np.ndarray, radius: float) -> np.ndarray:
    """Distance along each ray (origins o, unit directions u, (..., 2)) to a disc (centres c broadcast
    against them) of `radius`; inf when it misses or lies behind, 0 when the origin is inside."""
    oc = c - o
    along = np.sum(oc * u, axis=-1)
    d2 = np.sum(oc * oc, axis=-1) - along * along
    half = np.sqrt(np.maximum(radius * radius - d2, 0.0))
    t = along - half
    inside = np.sum(oc * oc, axis=-1) <= radius * radius
    return np.where(inside, 0.0, np.where((d2 <= radius * radius) & (t >= 0), t, np.inf))


def _ray_box(o: np.ndarray, u: np.ndarray, ob: Obstacle) -> np.ndarray:
    """Distance along each ray to an axis-aligned box (the slab test); inf when it misses."""
    assert ob.size is not None
    lo = np.array([ob.center[0] - ob.size[0] / 2, ob.center[1] - ob.size[1] / 2])
    hi = np.array([ob.center[0] + ob.size[0] / 2, ob.center[1] + ob.size[1] / 2])
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / u
        t1, t2 = (lo - o) * inv, (hi - o) * inv
    t_near = np.max(np.minimum(t1, t2), axis=-1)
    t_far = np.min(np.maximum(t1, t2), axis=-1)
    t_near = np.nan_to_num(t_near, nan=-np.inf)
    t_far = np.nan_to_num(t_far, nan=np.inf)
    hit = (t_far >= np.maximum(t_near, 0.0))
    return np.where(hit, np.maximum(t_near, 0.0), np.inf)
