"""Scenario files: a validated, frozen description of one experiment's world.

A scenario says what the world holds (arena, terrain, obstacles, difficult zones, target lights,
robot start); it says nothing about how robots decide. Every error names the key path, on one line:
"scenario default.yaml: targets[0].radius: must be > 0 (got -1)".
"""
from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from collabots_ros.sim import SimError

__all__ = [
    "Arena",
    "Closing",
    "GapZone",
    "Light",
    "Obstacle",
    "RobotStart",
    "Robots",
    "Scenario",
    "ScenarioError",
    "SlopeZone",
    "Target",
    "Terrain",
    "load_scenario",
]

Vec2 = tuple[float, float]


MAX_ROBOTS = 1024  # a scenario's robot count at most: the launcher's --robots and the world's robot_count allow as many


class ScenarioError(SimError):
    """A scenario file or dict that does not match the schema; the message names the key path."""


@dataclass(frozen=True)
class Arena:
    width: float = 8.0
    height: float = 8.0

    def contains(self, xy: Vec2) -> bool:
        return 0.0 <= xy[0] <= self.width and 0.0 <= xy[1] <= self.height


@dataclass(frozen=True)
class Obstacle:
    shape: str  # "box" | "cylinder"
    center: Vec2
    height: float = 0.2
    size: Vec2 | None = None  # box only: full extents (sx, sy)
    radius: float | None = None  # cylinder only

    def contains(self, xy: Vec2, margin: float = 0.0) -> bool:
        dx, dy = xy[0] - self.center[0], xy[1] - self.center[1]
        if self.shape == "cylinder":
            assert self.radius is not None
            return math.hypot(dx, dy) < self.radius + margin
        assert self.size is not None
        return abs(dx) < self.size[0] / 2 + margin and abs(dy) < self.size[1] / 2 + margin


@dataclass(frozen=True)
class GapZone:
    """A trench: `width` is measured along `axis` (the direction a robot must travel to cross it)."""

    center: Vec2
    width: float
    length: float
    depth: float
    axis: str  # "x" | "y"
    kind: str = "gap"

    def extent(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of the trench opening."""
        a, b = (self.width, self.length) if self.axis == "x" else (self.length, self.width)
        return (self.center[0] - a / 2, self.center[0] + a / 2, self.center[1] - b / 2, self.center[1] + b / 2)


@dataclass(frozen=True)
class SlopeZone:
    """A ramp rising towards +axis over a horizontal run `length`, then a plateau to the arena border."""

    center: Vec2
    width: float
    length: float
    angle_deg: float
    axis: str  # "x" | "y"
    kind: str = "slope"

    @property
    def rise(self) -> float:
        # plateau height: h = length * tan(angle)
        return self.length * math.tan(math.radians(self.angle_deg))

    def extent(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of the ramp itself (without the plateau)."""
        a, b = (self.length, self.width) if self.axis == "x" else (self.width, self.length)
        return (self.center[0] - a / 2, self.center[0] + a / 2, self.center[1] - b / 2, self.center[1] + b / 2)


@dataclass(frozen=True)
class Terrain:
    roughness: float = 0.005
    resolution: int = 64
    obstacles: tuple[Obstacle, ...] = ()
    difficult_zones: tuple[GapZone | SlopeZone, ...] = ()


@dataclass(frozen=True)
class Light:
    intensity: float = 1.0
    d0: float = 1.0
    height: float = 0.3


@dataclass(frozen=True)
class Target:
    center: Vec2
    radius: float
    light: Light = Light()


@dataclass(frozen=True)
class RobotStart:
    """The disc the robots are spread over at the start, by seeded rejection sampling."""

    center: Vec2  # m, world frame
    radius: float  # m


@dataclass(frozen=True)
class Robots:
    """How many robots, and where they start: the explicit `positions`, else spread over the `start` disc
    no closer than `min_spacing` (m, centre to centre)."""

    count: int
    start: RobotStart | None = None
    positions: tuple[Vec2, ...] | None = None
    min_spacing: float = 0.25


@dataclass(frozen=True)
class Closing:
    """A mid-run event: at sim time `at` the obstacle stands up (a passage closes)."""

    at: float
    obstacle: Obstacle


@dataclass(frozen=True)
class Scenario:
    name: str
    arena: Arena
    terrain: Terrain
    targets: tuple[Target, ...]
    robots: Robots
    seed: int = 0
    source: str = "<dict>"
    events: tuple[Closing, ...] = ()  # mid-run changes of the world, in time order

    @classmethod
    def from_dict(cls, d: Any, source: str = "<dict>") -> Scenario:
        return _Parser(source).scenario(d)

    def with_robots(self, n: int) -> Scenario:
        """This scenario with n robots (0: as it is), placed in its start disc; ScenarioError when it lists
        fixed positions or its disc cannot hold them (checked here, before anything is started)."""
        if not n or n == self.robots.count:
            return self
        if self.robots.start is None:
            raise ScenarioError(f"robot count {n}: scenario {self.name} places exactly {self.robots.count} robots "
                                f"(robots.positions, no robots.start)")
        sc = dataclasses.replace(self, robots=dataclasses.replace(self.robots, count=n, positions=None))
        sc.start_positions()
        return sc

    def start_positions(self) -> np.ndarray:
        """(count, 2) start positions: the explicit list, else seeded rejection sampling in the start disc."""
        cached = self.__dict__.get("_starts")
        if cached is None:  # computed once; frozen, so stored behind the dataclass's back
            cached = _start_positions(self, _Parser(self.source))
            object.__setattr__(self, "_starts", cached)
        return cached.copy()


def load_scenario(path: str | Path) -> Scenario:
    path = Path(path)
    source = path.name
    try:
        text = path.read_text()
    except OSError as exc:
        raise ScenarioError(f"scenario {source}: cannot read file ({exc.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        line = getattr(getattr(exc, "problem_mark", None), "line", None)
        where = f" at line {line + 1}" if line is not None else ""
        raise ScenarioError(f"scenario {source}: invalid YAML{where}") from None
    return Scenario.from_dict(data, source)


def scaled_scenario_dict(data: dict, source: str, robots: int) -> dict:
    """A scenario file's dict for `robots` robots at its own density: every length of the arena, its obstacles,
    targets (and their lights' d0), start disc and closing events times sqrt(robots / its count). The robots'
    bodies, spacing and sensors and the heights stay. A scenario with difficult zones (their widths and slopes
    are the bodies') or fixed start positions cannot be scaled: ScenarioError."""
    base = Scenario.from_dict(data, source)  # a valid file first: its errors are named as usual
    if base.terrain.difficult_zones:
        raise ScenarioError(f"scenario {source}: --scale-arena: its difficult zones are sized for the robots' bodies "
                            "and cannot be scaled")
    if base.robots.start is None:
        raise ScenarioError(f"scenario {source}: --scale-arena: it lists fixed start positions (robots.positions)")
    k = math.sqrt(robots / base.robots.count)
    out = copy.deepcopy(data)

    def shape(o: dict) -> None:
        o["center"] = [k * float(c) for c in o["center"]]
        for key in ("size", "radius"):
            if key in o:
                o[key] = [k * float(c) for c in o[key]] if key == "size" else k * float(o[key])

    out["name"] = f"{base.name}-{robots}"
    out["arena"] = {"width": k * base.arena.width, "height": k * base.arena.height}
    for o in (out.get("terrain") or {}).get("obstacles") or []:
        shape(o)
    for t in out.get("targets") or []:
        shape(t)
        if isinstance(t.get("light"), dict) and "d0" in t["light"]:
            t["light"]["d0"] = k * float(t["light"]["d0"])
    out["robots"] = dict(out["robots"], count=robots)
    shape(out["robots"]["start"])
    for e in out.get("events") or []:
        shape(e["close"])
    Scenario.from_dict(out, source).start_positions()  # the bodies fit the scaled disc
    return out


_REQUIRED = object()


class _Parser:
    """Walks the raw dict, checking each key against the schema and naming its path on error."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, path: str, msg: str) -> ScenarioError:
        return ScenarioError(f"scenario {self.source}: {path}: {msg}" if path else f"scenario {self.source}: {msg}")

    # -- leaf readers -------------------------------------------------------------------------
    def mapping(self, v: Any, path: str, allowed: tuple[str, ...]) -> Mapping[str, Any]:
        if v is None:
            v = {}
        if not isinstance(v, Mapping):
            raise self.fail(path, f"must be a mapping (got {type(v).__name__})")
        for k in v:
            if k not in allowed:
                sub = f"{path}.{k}" if path else str(k)
                raise self.fail(sub, f"unknown key (allowed: {', '.join(allowed)})")
        return v

    def get(self, m: Mapping[str, Any], key: str, path: str, default: Any = _REQUIRED) -> tuple[Any, str]:
        sub = f"{path}.{key}" if path else key
        if key not in m or m[key] is None:
            if default is _REQUIRED:
                raise self.fail(sub, "required key missing")
            return default, sub
        return m[key], sub

    def number(
        self, m: Mapping[str, Any], key: str, path: str, default: Any = _REQUIRED,
        gt: float | None = None, ge: float | None = None, le: float | None = None, lt: float | None = None,
    ) -> float:
        v, sub = self.get(m, key, path, default)
        return self.check_number(v, sub, gt=gt, ge=ge, le=le, lt=lt)

    def check_number(self, v: Any, sub: str, gt: float | None = None, ge: float | None = None,
                     le: float | None = None, lt: float | None = None) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.fail(sub, f"must be a number (got {v!r})")
        v = float(v)
        if not math.isfinite(v):
            raise self.fail(sub, f"must be finite (got {v!r})")
        if gt is not None and not v > gt:
            raise self.fail(sub, f"must be > {gt:g} (got {v:g})")
        if ge is not None and not v >= ge:
            raise self.fail(sub, f"must be >= {ge:g} (got {v:g})")
        if le is not None and not v <= le:
            raise self.fail(sub, f"must be <= {le:g} (got {v:g})")
        if lt is not None and not v < lt:
            raise self.fail(sub, f"must be < {lt:g} (got {v:g})")
        return v

    def integer(self, m: Mapping[str, Any], key: str, path: str, default: Any = _REQUIRED,
                lo: int | None = None, hi: int | None = None) -> int:
        v, sub = self.get(m, key, path, default)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.fail(sub, f"must be an integer (got {v!r})")
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            raise self.fail(sub, f"must be in {lo}..{hi} (got {v})")
        return v

    def string(self, m: Mapping[str, Any], key: str, path: str, default: Any = _REQUIRED,
               choices: tuple[str, ...] | None = None) -> str:
        v, sub = self.get(m, key, path, default)
        if not isinstance(v, str) or not v:
            raise self.fail(sub, f"must be a non-empty string (got {v!r})")
        if choices is not None and v not in choices:
            raise self.fail(sub, f"must be one of {'|'.join(choices)} (got {v!r})")
        return v

    def vec2(self, v: Any, sub: str, check: Callable[[float, str], float] | None = None) -> Vec2:
        if not isinstance(v, (list, tuple)) or len(v) != 2:
            raise self.fail(sub, f"must be a list [x, y] of two numbers (got {v!r})")
        x = self.check_number(v[0], f"{sub}[0]")
        y = self.check_number(v[1], f"{sub}[1]")
        if check is not None:
            x, y = check(x, f"{sub}[0]"), check(y, f"{sub}[1]")
        return (x, y)

    def inside(self, xy: Vec2, sub: str, arena: Arena) -> Vec2:
        if not arena.contains(xy):
            raise self.fail(sub, f"must lie inside the arena [0, {arena.width:g}] x [0, {arena.height:g}] "
                                 f"(got [{xy[0]:g}, {xy[1]:g}])")
        return xy

    def seq(self, v: Any, sub: str) -> list[Any]:
        if v is None:
            return []
        if not isinstance(v, list):
            raise self.fail(sub, f"must be a list (got {type(v).__name__})")
        return v

    # -- tree ----------------------------------------------------------------------------------
    def scenario(self, d: Any) -> Scenario:
        if not isinstance(d, Mapping):
            raise self.fail("", f"top level must be a mapping (got {type(d).__name__})")
        m = self.mapping(d, "", ("name", "seed", "arena", "terrain", "targets", "robots", "events"))
        name = self.string(m, "name", "")
        seed = self.integer(m, "seed", "", 0, lo=0, hi=2**32 - 1)
        am = self.mapping(m.get("arena"), "arena", ("width", "height"))
        arena = Arena(self.number(am, "width", "arena", 8.0, gt=0), self.number(am, "height", "arena", 8.0, gt=0))
        terrain = self.terrain(m.get("terrain"), arena)
        raw_targets, tpath = self.get(m, "targets", "")
        targets = tuple(self.target(t, f"{tpath}[{i}]", arena) for i, t in enumerate(self.seq(raw_targets, tpath)))
        if not targets:
            raise self.fail(tpath, "must list at least one target")
        raw_robots, rpath = self.get(m, "robots", "")
        robots = self.robots(raw_robots, rpath, arena)
        events = tuple(sorted((self.event(e, f"events[{i}]", arena)
                               for i, e in enumerate(self.seq(m.get("events"), "events"))), key=lambda e: e.at))
        sc = Scenario(name=name, arena=arena, terrain=terrain, targets=targets, robots=robots, seed=seed,
                      source=self.source, events=events)
        sc.start_positions()  # placement must be feasible: fail at load, not at spawn
        return sc

    def terrain(self, v: Any, arena: Arena) -> Terrain:
        m = self.mapping(v, "terrain", ("roughness", "resolution", "obstacles", "difficult_zones"))
        roughness = self.number(m, "roughness", "terrain", 0.005, ge=0, le=0.1)
        resolution = self.integer(m, "resolution", "terrain", 64, lo=8, hi=512)
        obstacles = tuple(self.obstacle(o, f"terrain.obstacles[{i}]", arena)
                          for i, o in enumerate(self.seq(m.get("obstacles"), "terrain.obstacles")))
        zones = tuple(self.zone(z, f"terrain.difficult_zones[{i}]", arena)
                      for i, z in enumerate(self.seq(m.get("difficult_zones"), "terrain.difficult_zones")))
        return Terrain(roughness, resolution, obstacles, zones)

    def obstacle(self, v: Any, path: str, arena: Arena) -> Obstacle:
        if not isinstance(v, Mapping):
            raise self.fail(path, f"must be a mapping (got {type(v).__name__})")
        shape = self.string(v, "shape", path, choices=("box", "cylinder"))
        allowed = ("shape", "center", "height") + (("size",) if shape == "box" else ("radius",))
        m = self.mapping(v, path, allowed)
        center = self.inside(self.vec2(self.get(m, "center", path)[0], f"{path}.center"), f"{path}.center", arena)
        height = self.number(m, "height", path, 0.2, gt=0)
        if shape == "box":
            size_raw, spath = self.get(m, "size", path)
            positive = lambda x, s: self.check_number(x, s, gt=0)
            return Obstacle("box", center, height, size=self.vec2(size_raw, spath, positive))
        return Obstacle("cylinder", center, height, radius=self.number(m, "radius", path, gt=0))

    def event(self, v: Any, path: str, arena: Arena) -> Closing:
        m = self.mapping(v, path, ("at", "close"))
        at = self.number(m, "at", path, gt=0)
        raw, sub = self.get(m, "close", path)
        return Closing(at, self.obstacle(raw, sub, arena))

    def zone(self, v: Any, path: str, arena: Arena) -> GapZone | SlopeZone:
        if not isinstance(v, Mapping):
            raise self.fail(path, f"must be a mapping (got {type(v).__name__})")
        kind = self.string(v, "kind", path, choices=("gap", "slope"))
        last = "depth" if kind == "gap" else "angle_deg"
        m = self.mapping(v, path, ("kind", "center", "width", "length", last, "axis"))
        center = self.inside(self.vec2(self.get(m, "center", path)[0], f"{path}.center"), f"{path}.center", arena)
        width = self.number(m, "width", path, gt=0)
        length = self.number(m, "length", path, gt=0)
        axis = self.string(m, "axis", path, choices=("x", "y"))
        if kind == "gap":
            return GapZone(center, width, length, self.number(m, "depth", path, gt=0, le=5.0), axis)
        return SlopeZone(center, width, length, self.number(m, "angle_deg", path, gt=0, lt=80), axis)

    def target(self, v: Any, path: str, arena: Arena) -> Target:
        m = self.mapping(v, path, ("center", "radius", "light"))
        if not m:
            raise self.fail(f"{path}.center", "required key missing")
        center = self.inside(self.vec2(self.get(m, "center", path)[0], f"{path}.center"), f"{path}.center", arena)
        radius = self.number(m, "radius", path, gt=0)
        lm = self.mapping(m.get("light"), f"{path}.light", ("intensity", "d0", "height"))
        lp = f"{path}.light"
        light = Light(self.number(lm, "intensity", lp, 1.0, ge=0), self.number(lm, "d0", lp, 1.0, gt=0),
                      self.number(lm, "height", lp, 0.3, ge=0))
        return Target(center, radius, light)

    def robots(self, v: Any, path: str, arena: Arena) -> Robots:
        m = self.mapping(v, path, ("count", "start", "positions", "min_spacing"))
        count = self.integer(m, "count", path, lo=1, hi=MAX_ROBOTS)
        min_spacing = self.number(m, "min_spacing", path, 0.25, gt=0)
        positions: tuple[Vec2, ...] | None = None
        if m.get("positions") is not None:
            ppath = f"{path}.positions"
            raw = self.seq(m["positions"], ppath)
            if len(raw) != count:
                raise self.fail(ppath, f"must list exactly count={count} positions (got {len(raw)})")
            positions = tuple(self.inside(self.vec2(p, f"{ppath}[{i}]"), f"{ppath}[{i}]", arena)
                              for i, p in enumerate(raw))
        start: RobotStart | None = None
        if m.get("start") is not None or positions is None:
            sm = self.mapping(self.get(m, "start", path)[0], f"{path}.start", ("center", "radius"))
            spath = f"{path}.start"
            center = self.inside(self.vec2(self.get(sm, "center", spath)[0], f"{spath}.center"),
                                 f"{spath}.center", arena)
            start = RobotStart(center, self.number(sm, "radius", spath, gt=0))
        return Robots(count, start, positions, min_spacing)


def _start_positions(sc: Scenario, parser: _Parser) -> np.ndarray:
    r = sc.robots
    margin = r.min_spacing / 2  # keep a body clear of walls and obstacles
    if r.positions is not None:
        pts = np.asarray(r.positions, dtype=float)
        for i in range(len(pts)):
            for j in range(i):
                d = float(np.hypot(*(pts[i] - pts[j])))
                if d < r.min_spacing - 1e-9:  # float slack: 2.4 - 0.17 is 0.16999...
                    raise parser.fail(f"robots.positions[{i}]", f"is {d:.3f} m from robots.positions[{j}]; "
                                                                f"min_spacing is {r.min_spacing:g}")
            for k, ob in enumerate(sc.terrain.obstacles):
                if ob.contains(tuple(pts[i]), margin):
                    raise parser.fail(f"robots.positions[{i}]", f"overlaps terrain.obstacles[{k}]")
        return pts
    assert r.start is not None
    rng = np.random.default_rng(sc.seed)
    cx, cy = r.start.center
    pts_l: list[np.ndarray] = []
    tries = misses = 0
    while len(pts_l) < r.count:
        tries += 1
        # give up once the disc is full: 2000 draws in a row place nobody (not after 2000 x count draws, which
        # at a few hundred robots takes minutes of distance checks)
        if tries > 2000 * r.count or misses > 2000:
            raise parser.fail("robots.start", f"cannot place {r.count} robots {r.min_spacing:g} m apart in a "
                                              f"disc of radius {r.start.radius:g} (placed {len(pts_l)})")
        misses += 1
        # uniform in the disc: radius ~ R*sqrt(u)
        rad = r.start.radius * math.sqrt(rng.random())
        ang = 2 * math.pi * rng.random()
        p = np.array([cx + rad * math.cos(ang), cy + rad * math.sin(ang)])
        if not (margin <= p[0] <= sc.arena.width - margin and margin <= p[1] <= sc.arena.height - margin):
            continue
        if any(ob.contains((p[0], p[1]), margin) for ob in sc.terrain.obstacles):
            continue
        if any(_in_extent(z.extent(), p, margin) for z in sc.terrain.difficult_zones):
            continue
        if pts_l and float(np.min(np.hypot(*(np.asarray(pts_l) - p).T))) < r.min_spacing:
            continue
        pts_l.append(p)
        misses = 0
    return np.array(pts_l)


def _in_extent(ext: tuple[float, float, float, float], p: np.ndarray, margin: float) -> bool:
    return ext[0] - margin < p[0] < ext[1] + margin and ext[2] - margin < p[1] < ext[3] + margin
