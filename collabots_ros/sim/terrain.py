"""A scenario's static world in pybullet: the floor (roughness, carved gaps, lip relief), walls,
obstacles and difficult zones (gap lips, slope ramps and plateaus). Built once by World.

`heightfield` is pure numpy (the floor's samples); `build` makes the pybullet bodies.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p

from collabots_ros.sim.scenario import Arena, GapZone, Obstacle, Scenario, SlopeZone

__all__ = ["LIP_RELIEF", "Gate", "StaticWorld", "build", "heightfield", "plateau_extent"]

LIP_RELIEF = 0.003  # m, heightfield samples under a gap's lip boxes sink this far below the box tops


@dataclass(frozen=True)
class StaticWorld:
    """The static bodies of a built scenario."""

    static: frozenset[int]  # every static body id (floor, walls, obstacles, zones)
    floor: int  # the floor's body id
    cell: tuple[float, float]  # m, heightfield sample spacing in x and y
    wall_top: float  # m, height of the walls' tops (above every obstacle and plateau)
    gates: tuple[Gate, ...] = ()  # the scenario's closings (events), buried until their time


GATE_DEPTH = 2.0  # m a closing's obstacle waits under the floor: below every ray, body and zone


@dataclass
class Gate:
    """A closing (scenario.events): a static obstacle built under the floor at the start, so it is in the
    world's body index from the first step, and raised into place at its time (world node's loop)."""

    at: float  # sim s
    body: int
    cid: int
    raised: tuple[float, float, float]  # its base position once closed
    closed: bool = False

    def update(self, t: float) -> bool:
        """Raise the obstacle once t has come; True on the step it closes."""
        if self.closed or t < self.at:
            return False
        p.resetBasePositionAndOrientation(self.body, list(self.raised), [0, 0, 0, 1], physicsClientId=self.cid)
        self.closed = True
        return True


def build(scenario: Scenario, cid: int) -> StaticWorld:
    """Create the scenario's static bodies in physics client `cid`."""
    static: set[int] = set()
    floor, cell = _floor(scenario, cid, static)
    top = _walls(scenario, cid, static)
    _obstacles(scenario, cid, static)
    _zones(scenario, cid, static, cell)
    gates = []
    for ev in scenario.events:
        body = _obstacle(ev.obstacle, cid, static, lift=-GATE_DEPTH)
        raised = p.getBasePositionAndOrientation(body, physicsClientId=cid)[0]
        gates.append(Gate(ev.at, body, cid, (raised[0], raised[1], raised[2] + GATE_DEPTH)))
    return StaticWorld(frozenset(static), floor, cell, top, tuple(gates))


def heightfield(scenario: Scenario) -> tuple[np.ndarray, float, float]:
    """Heights (ny, nx) sampled at x = i*cx, y = j*cy; gaps carved, roughness cleared near zones."""
    sc = scenario
    t = sc.terrain
    nx = ny = t.resolution + 1
    cx, cy = sc.arena.width / t.resolution, sc.arena.height / t.resolution
    rng = np.random.default_rng(sc.seed)
    # roughness = amplitude: heights uniform in [-roughness, +roughness], one draw per sample
    h = rng.uniform(-t.roughness, t.roughness, size=(ny, nx)) if t.roughness > 0 else np.zeros((ny, nx))
    xs = np.arange(nx) * cx
    ys = np.arange(ny) * cy
    gx, gy = np.meshgrid(xs, ys)
    for z in t.difficult_zones:
        x0, x1, y0, y1 = z.extent()
        if isinstance(z, SlopeZone):  # flat under the ramp and plateau so the ramp foot has no step
            px0, px1, py0, py1 = plateau_extent(z, scenario.arena)
            x0, x1, y0, y1 = min(x0, px0), max(x1, px1), min(y0, py0), max(y1, py1)
        near = (gx > x0 - 3 * cx) & (gx < x1 + 3 * cx) & (gy > y0 - 3 * cy) & (gy < y1 + 3 * cy)
        h[near] = 0.0
    for z in t.difficult_zones:
        if isinstance(z, GapZone):
            x0, x1, y0, y1 = z.extent()
            # one cell beyond the opening: the sloped cell walls end up under the lip boxes
            inside = (gx > x0 - cx) & (gx < x1 + cx) & (gy > y0 - cy) & (gy < y1 + cy)
            # the crease where the floor meets a carved cell lies under a lip box, flush with its top: a
            # body on the lip touched it and was held there (pushed towards the trench, up to 1.6 N);
            # sink the samples under the lips a little so only the box's flat top carries the body
            if z.axis == "x":
                under = (((gx > x0 - 2 * cx) & (gx <= x0 - cx)) | ((gx >= x1 + cx) & (gx < x1 + 2 * cx))) \
                    & (gy >= y0) & (gy <= y1)
            else:
                under = (((gy > y0 - 2 * cy) & (gy <= y0 - cy)) | ((gy >= y1 + cy) & (gy < y1 + 2 * cy))) \
                    & (gx >= x0) & (gx <= x1)
            h[under & ~inside] = np.minimum(h[under & ~inside], -LIP_RELIEF)
            h[inside] = -z.depth
    return h, cx, cy


def plateau_extent(z: SlopeZone, a: Arena) -> tuple[float, float, float, float]:
    """The plateau at a ramp's top: from the raised end to the arena edge."""
    x0, x1, y0, y1 = z.extent()
    return (x1, a.width, y0, y1) if z.axis == "x" else (x0, x1, y1, a.height)


def _floor(scenario: Scenario, c: int, static: set[int]) -> tuple[int, tuple[float, float]]:
    """The floor: a plane when flat, else the heightfield (terrain.heightfield)."""
    h, cx, cy = heightfield(scenario)
    ny, nx = h.shape
    hmin, hmax = float(h.min()), float(h.max())
    if hmax - hmin < 1e-9:
        shape = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=c)
        body = p.createMultiBody(0, shape, basePosition=[0, 0, hmin], physicsClientId=c)
    else:
        # heightfield data index = i + j*numRows: i runs along x (rows), j along y (columns)
        # internal-edge filtering: without it a body sliding across a triangle seam meets the seam's
        # edge as a wall (2 of 30 straight runs stuck on 3 mm roughness; 0 of 30 with it)
        shape = p.createCollisionShape(
            p.GEOM_HEIGHTFIELD, meshScale=[cx, cy, 1.0], heightfieldData=h.ravel().tolist(),
            numHeightfieldRows=nx, numHeightfieldColumns=ny, flags=p.GEOM_CONCAVE_INTERNAL_EDGE,
            physicsClientId=c)
        # pybullet centres the heightfield on its height range: lift it by the mid height
        arena = scenario.arena
        body = p.createMultiBody(0, shape, basePosition=[arena.width / 2, arena.height / 2, (hmin + hmax) / 2],
                                 physicsClientId=c)
    static.add(body)
    return body, (cx, cy)


def _box(cid: int, static: set[int], lo: tuple[float, float, float], hi: tuple[float, float, float],
         orientation: tuple[float, float, float, float] = (0, 0, 0, 1), center: np.ndarray | None = None) -> int:
    half = [(b - a) / 2 for a, b in zip(lo, hi)]
    pos = [(a + b) / 2 for a, b in zip(lo, hi)] if center is None else list(center)
    shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=cid)
    body = p.createMultiBody(0, shape, basePosition=pos, baseOrientation=list(orientation),
                             physicsClientId=cid)
    static.add(body)
    return body


def _walls(scenario: Scenario, cid: int, static: set[int]) -> float:
    """The four arena walls; returns their top height."""
    a = scenario.arena
    top = 0.5 + max([z.rise for z in scenario.terrain.difficult_zones if isinstance(z, SlopeZone)],
                    default=0.0)
    t, lo = 0.1, -1.0
    _box(cid, static, (-t, -t, lo), (0, a.height + t, top))
    _box(cid, static, (a.width, -t, lo), (a.width + t, a.height + t, top))
    _box(cid, static, (0, -t, lo), (a.width, 0, top))
    _box(cid, static, (0, a.height, lo), (a.width, a.height + t, top))
    return top


def _obstacles(scenario: Scenario, c: int, static: set[int]) -> None:
    """Boxes and cylinders standing on the floor."""
    for ob in scenario.terrain.obstacles:
        _obstacle(ob, c, static)


def _obstacle(ob: Obstacle, c: int, static: set[int], lift: float = 0.0) -> int:
    """One box or cylinder on the floor (lift < 0: that far under it); returns its body id."""
    sink = 0.05  # buried a little so roughness leaves no slit under the obstacle
    hz = (ob.height + sink) / 2
    if ob.shape == "box":
        assert ob.size is not None
        return _box(c, static, (ob.center[0] - ob.size[0] / 2, ob.center[1] - ob.size[1] / 2, -sink + lift),
                    (ob.center[0] + ob.size[0] / 2, ob.center[1] + ob.size[1] / 2, ob.height + lift))
    shape = p.createCollisionShape(p.GEOM_CYLINDER, radius=ob.radius, height=2 * hz, physicsClientId=c)
    body = p.createMultiBody(0, shape, basePosition=[ob.center[0], ob.center[1], hz - sink + lift],
                             physicsClientId=c)
    static.add(body)
    return body


def _zones(scenario: Scenario, cid: int, static: set[int], cell: tuple[float, float]) -> None:
    """Gap lips and slope ramps with their plateaus."""
    cx, cy = cell
    for z in scenario.terrain.difficult_zones:
        x0, x1, y0, y1 = z.extent()
        if isinstance(z, GapZone):
            bottom = -z.depth - 0.05
            if z.axis == "x":  # vertical lips at x0 and x1 hide the heightfield's sloped cells
                _box(cid, static, (x0 - 2 * cx, y0, bottom), (x0, y1, 0.0))
                _box(cid, static, (x1, y0, bottom), (x1 + 2 * cx, y1, 0.0))
            else:
                _box(cid, static, (x0, y0 - 2 * cy, bottom), (x1, y0, 0.0))
                _box(cid, static, (x0, y1, bottom), (x1, y1 + 2 * cy, 0.0))
            continue
        th = math.radians(z.angle_deg)
        run = z.length
        slant = run / math.cos(th)
        thick = 0.1
        if z.axis == "x":
            q = p.getQuaternionFromEuler([0, -th, 0])  # +x end raised
            normal = np.array([-math.sin(th), 0, math.cos(th)])
            top_mid = np.array([(x0 + x1) / 2, (y0 + y1) / 2, z.rise / 2])
            half_len = (slant / 2, (y1 - y0) / 2)
        else:
            q = p.getQuaternionFromEuler([th, 0, 0])  # +y end raised
            normal = np.array([0, -math.sin(th), math.cos(th)])
            top_mid = np.array([(x0 + x1) / 2, (y0 + y1) / 2, z.rise / 2])
            half_len = ((x1 - x0) / 2, slant / 2)
        centre = top_mid - normal * thick / 2
        lo = (-half_len[0], -half_len[1], -thick / 2)
        hi = (half_len[0], half_len[1], thick / 2)
        _box(cid, static, lo, hi, orientation=q, center=centre)
        px0, px1, py0, py1 = plateau_extent(z, scenario.arena)
        _box(cid, static, (px0, py0, -0.05), (px1, py1, z.rise))
