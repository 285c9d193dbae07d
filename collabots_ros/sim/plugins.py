"""A controller plug-in (behaviour/plugin.py) in the loop without ROS (sim.loop.SimLoop): the kinematic
backend (seconds) or the pybullet World (sim.assembly_harness.WorldBodies), the same Robot, Perception and
Action as over processes, and the pattern's metric from ground truth (metrics/patterns.py).

    collabots sim --controller flocking --scenario open --duration 30        # kinematic
    collabots sim --controller my_flock.py:Flock --scenario open --pybullet
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from collabots_ros.trust.plausibility import MapBounds
from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.behaviour.perception import Action, Perception
from collabots_ros.behaviour.plugin import Guarded, Pheromone, Robot, load_plugin, params_from, plugin_name
from collabots_ros.core.pheromone import PheromoneParams, PheromoneTable
from collabots_ros.core.topomap import TopologicalMap
from collabots_ros.metrics.patterns import PatternMeter
from collabots_ros.sim.kinematic import Disc, KinematicParams, KinematicWorld
from collabots_ros.sim.loop import SimLoop
from collabots_ros.sim.scenario import Scenario

__all__ = ["PluginRobot", "PluginRun"]


class PluginRobot:
    """One robot's plug-in, guarded (a failure stops this robot with one error line), in SimLoop's place of
    a Controller. offset: added to the backend's positions (the kinematic arena is centred on 0, the
    scenario's frame starts at 0)."""

    def __init__(self, cls: type, robot: Robot, offset: tuple[float, float] = (0.0, 0.0), name: str = "") -> None:
        self.robot_id, self.robot = robot.robot_id, robot
        self.links = robot.links
        self.plugin = cls(robot)
        self.guarded = Guarded(self.plugin, name or plugin_name(cls), robot.robot_id, robot.body)
        self.offset = offset

    @property
    def error(self) -> str | None:
        return self.guarded.error

    def step(self, p: Perception) -> Action:
        p.x, p.y = p.x + self.offset[0], p.y + self.offset[1]
        a, failed = self.guarded.step(p)
        if failed:
            print(failed, file=sys.stderr, flush=True)
            self.links.take()
        return a


@dataclass
class PluginRun:
    """N robots of a scenario, each with the plug-in `spec`, in the kinematic world (pybullet=False: bodies
    as unicycles, discs for obstacles, square arenas) or in the pybullet World."""

    spec: str
    scenario: Scenario
    seed: int = 1
    pybullet: bool = False
    values: dict = field(default_factory=dict)  # robot parameter values (plug-in's and body's), as -p gives
    comm_range: float = 1.5  # m: the robot parameter's default (specs/robot.py, above sim/; a test holds them equal)

    def __post_init__(self) -> None:
        sc = self.scenario
        self.cls = load_plugin(self.spec)
        body = BehaviourParams.from_values(self.values)
        w, h = sc.arena.width, sc.arena.height
        pts = sc.start_positions()
        yaws = np.random.default_rng(sc.seed + 1).uniform(-math.pi, math.pi, len(pts))
        offset = (0.0, 0.0)
        if self.pybullet:
            from collabots_ros.sim.assembly_harness import WorldBodies
            from collabots_ros.sim.physics import World
            world = World(sc)
            world.spawn_robots(list(yaws))
            world.step(round(0.2 / world.params.time_step))  # settle onto the terrain
            self.world = world
            self.bodies = WorldBodies(world, 0.1, np.random.default_rng(self.seed), cliff=True)
        else:
            if abs(w - h) > 1e-9:
                raise ValueError(f"the kinematic backend needs a square arena ({sc.name} is {w} x {h} m)")
            half = w / 2.0
            offset = (half, half)
            targets = [Disc(t.center[0] - half, t.center[1] - half, t.radius, t.light.intensity) for t in sc.targets]
            obstacles = [Disc(o.center[0] - half, o.center[1] - half,
                              o.radius if o.shape == "cylinder" else 0.5 * math.hypot(*o.size)) for o in sc.terrain.obstacles]
            starts = np.column_stack([pts[:, 0] - half, pts[:, 1] - half, yaws])
            wp = KinematicParams(arena_half=half, comm_range=self.comm_range, n_rays=8, range_max=0.6,
                             light_scale=sc.targets[0].light.d0)
            self.bodies = KinematicWorld(starts, targets[0], wp, obstacles, body.robot_radius, body.max_speed,
                                         body.max_omega, np.random.default_rng(self.seed), more_targets=targets[1:])
        spacing = float(self.values.get("map_spacing", 0.5))
        topomap = TopologicalMap.grid(0.0, 0.0, w, h, spacing)
        config = {"map_spacing": spacing, "assembly": False, **self.values}
        params = params_from(self.cls, self.values)
        self.robots = {}
        for rid in range(len(pts)):
            table = PheromoneTable(PheromoneParams(), owner=str(rid))
            robot = Robot(rid, params if params is None else type(params)(**vars(params)), BehaviourParams.from_values(self.values),
                          np.random.default_rng([self.seed, rid]), Pheromone(table, topomap),
                          arena=MapBounds(0.0, 0.0, w, h), config=config, log=lambda line: None)
            self.robots[rid] = PluginRobot(self.cls, robot, offset, self.spec)
        self.offset = offset
        self.loop = SimLoop(self.bodies, dict(self.robots), self.comm_range)
        self.meter = PatternMeter(getattr(self.cls, "metric", None) or "nearest_neighbour", arena=(w, h),
                                  targets=[(t.center[0], t.center[1], t.light.intensity) for t in sc.targets])
        self._evaporated = 0.0

    @property
    def t(self) -> float:
        return self.bodies.t

    def truth(self) -> tuple[np.ndarray, np.ndarray]:
        """(N, 2) true positions in the scenario's frame and (N,) true headings."""
        ids = self.bodies.robot_ids()
        if self.pybullet:
            gt = [self.world.ground_truth(i) for i in ids]
            return np.array([g[:2] for g in gt]), np.array([g[2] for g in gt])
        b = self.bodies
        return b.pose[ids, :2] + np.asarray(self.offset), b.pose[ids, 2]

    def step(self) -> None:
        self.loop.step()
        self._deposits()
        xy, yaw = self.truth()
        ids = self.bodies.robot_ids()
        opinions = {rid: self.meter.opinion(a.state.target_x, a.state.target_y) for rid, a in self.loop.actions.items()}
        self.meter.add(self.t, xy, yaw, opinions, ids)

    def _deposits(self) -> None:
        """Deposits laid this tick reach the robots within comm_range (merged once), as PheromoneDeposit does;
        every table evaporates on its period."""
        where = self.bodies.where(list(self.robots))
        for rid, r in self.robots.items():
            for _path, dep in r.robot.pheromone.take():
                for other, o in self.robots.items():
                    if other != rid and math.dist(where[rid], where[other]) <= self.comm_range:
                        o.robot.pheromone.table.merge(dep)
        period = PheromoneParams().evaporation_period
        while self.t - self._evaporated >= period:
            self._evaporated += period
            for r in self.robots.values():
                r.robot.pheromone.table.evaporate()

    def run(self, duration: float) -> dict:
        while self.t < duration - 1e-9:
            self.step()
        return self.summary()

    def summary(self) -> dict:
        out = self.meter.summary()
        out["errors"] = [r.error for r in self.robots.values() if r.error]
        out["sim_time"] = round(self.t, 3)
        return out

    def close(self) -> None:
        if self.pybullet:
            self.world.close()


def scenario_named(name: str) -> Scenario:
    from collabots_ros.config_paths import find_scenario
    from collabots_ros.sim.scenario import load_scenario
    return load_scenario(Path(find_scenario(name)))
