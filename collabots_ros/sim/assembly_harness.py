"""A no-ROS harness for self-assembly on a gap: N robots, each with the real Controller and layer 5
(SelfAssembly), in the real pybullet World, stepped by the one simulation loop (sim.loop.SimLoop).

`WorldBodies` is the loop's pybullet backend: it reads each robot's sensors as the world node publishes
them (odometry, proximity from the body centre, light, ground, cliff), drives World.set_command, and
executes link requests with World.attach / World.detach (the /world/link service over ROS). Ground truth
is used only by the medium's range check and the measurement (HarnessResult), never by a robot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Self

import numpy as np
import yaml

from collabots_ros.behaviour.assembly import AssemblyParams, SelfAssembly
from collabots_ros.behaviour.chirp import TargetEstimate
from collabots_ros.trust.plausibility import MapBounds
from collabots_ros.behaviour.controller import Controller
from collabots_ros.behaviour.layers.steering import ring_radius
from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.behaviour.perception import Perception
from collabots_ros.sim import SimError
from collabots_ros.sim.loop import SimLoop
from collabots_ros.sim.physics import World, WorldParams
from collabots_ros.sim.scenario import Scenario
from collabots_ros.sim.sensors import RAY_OFFSET

__all__ = ["AssemblyHarness", "HarnessParams", "HarnessResult", "WorldBodies", "gap_scenario"]

GAP_YAML = Path(__file__).resolve().parents[2] / "config" / "scenarios" / "gap.yaml"


def gap_scenario(count: int, seed: int, path: Path = GAP_YAML, start_radius: float | None = None) -> Scenario:
    """gap.yaml with another robot count and seed (the seed moves the sampled starts and headings)."""
    if count < 1:
        raise SimError(f"gap_scenario: count must be >= 1 (got {count})")
    d = yaml.safe_load(Path(path).read_text())
    d["seed"], d["robots"]["count"] = int(seed), int(count)
    if start_radius is not None:
        d["robots"]["start"]["radius"] = float(start_radius)
    return Scenario.from_dict(d, source=f"{Path(path).name} (count {count}, seed {seed})")


# m, RobotState and chirps are heard within this distance in the harness: not the robot node's comm_range
# (specs/robot.py) but the range the harness's gap runs and tests were measured with (docs/assembly.md)
HARNESS_COMM_RANGE = 4.0


@dataclass(frozen=True)
class HarnessParams:
    control_period: float = 0.1  # s, 10 Hz like the robot node
    comm_range: float = HARNESS_COMM_RANGE  # m (see HARNESS_COMM_RANGE)
    cliff: bool = True  # robots carry the world's cliff (drop) sensor; False: no cliff sensor (nan)

    def __post_init__(self) -> None:
        for name in ("control_period", "comm_range"):
            if not getattr(self, name) > 0:
                raise SimError(f"HarnessParams.{name}: must be > 0 (got {getattr(self, name)!r})")


class WorldBodies:
    """The pybullet World as a Physics backend of sim.loop.SimLoop, with link bookkeeping."""

    def __init__(self, world: World, control_period: float, rng: np.random.Generator, cliff: bool) -> None:
        self.world, self.rng, self.cliff = world, rng, cliff
        self.per_tick = max(1, round(control_period / world.params.time_step))
        self.attach_ok = self.attach_refused = self.detach_ok = 0
        self.refusals: list[str] = []

    @property
    def t(self) -> float:
        return self.world.sim_time

    def robot_ids(self) -> list[int]:
        return list(self.world.robot_ids)

    def sense(self, ids: list[int]) -> list[Perception]:
        w = self.world
        if not ids:
            return []
        r = w.params.robot_radius
        scans = w.proximity_many(ids, self.rng) + r + RAY_OFFSET  # from the body centre, as the world node sends
        range_max = r + RAY_OFFSET + w.params.proximity_range
        drops = w.cliff_many(ids) if self.cliff else np.full(len(ids), math.nan)
        out = []
        for k, rid in enumerate(ids):
            x, y, yaw, vx, vy, wz = w.odometry(rid, self.rng)
            out.append(Perception(t=w.sim_time, x=x, y=y, yaw=yaw, vx=vx, vy=vy, omega=wz, ranges=scans[k],
                                  ray_angles=np.asarray(w.ray_angles), range_max=range_max,
                                  light=w.light(rid, self.rng), on_target=w.ground(rid), cliff=float(drops[k])))
        return out

    def where(self, ids: list[int]) -> dict[int, tuple[float, float]]:
        return {rid: self.world.ground_truth(rid)[:2] for rid in ids}

    def actuate(self, robot_id: int, v: float, omega: float) -> None:
        self.world.set_command(robot_id, v, omega)

    def link(self, a: int, b: int, attach: bool, hinge: bool = False) -> bool:
        if attach:
            ok, reason = self.world.attach(a, b, hinge=hinge)
            self.attach_ok += ok
            self.attach_refused += not ok
            if not ok:
                self.refusals.append(reason)
            return ok
        ok = self.world.detach(a, b)
        self.detach_ok += ok
        return ok

    def advance(self) -> None:
        self.world.step(self.per_tick)


@dataclass
class HarnessResult:
    success: bool
    time: float  # sim s when the need-th robot reached the target: on its disc or its ring (or the end of the run)
    cross_time: float  # sim s when the need-th robot got past the gap (nan if fewer did)
    found_time: float  # sim s when the first robot stood on the target disc (nan if none did)
    at_target: list[int]  # robots that reached the target (on the disc or on its ring) at some time
    on_target: list[int]  # robots that stood on the target disc (ground sensor) at some time
    crossed: list[int]  # robots whose centre is past the gap's far edge
    in_gap: list[int]  # robots below the ground (fell into the trench)
    attach_ok: int
    attach_refused: int
    detach_ok: int
    max_links: int
    phases: dict[int, str]


class AssemblyHarness:
    """Runs the robots of a scenario (World from pybullet), each with the real Controller, with or without
    layer 5."""

    def __init__(self, scenario: Scenario, *, assemble: bool = True, seed: int = 0,
                 world_params: WorldParams | None = None, assembly_params: AssemblyParams | None = None,
                 params: HarnessParams | None = None, behaviour: BehaviourParams | None = None) -> None:
        self.params = params if params is not None else HarnessParams()
        self.world = World(scenario, world_params)
        ids = self.world.spawn_robots()
        self.world.step(round(0.2 / self.world.params.time_step))  # settle onto the terrain
        ap = assembly_params if assembly_params is not None else AssemblyParams(
            robot_radius=self.world.params.robot_radius, contact_range=self.world.contact_range())
        bp = behaviour if behaviour is not None else BehaviourParams()
        # layer 4 rings the disc at R = radius + robot radius + ring_margin: a robot within R + one body
        # of a target's centre has reached it (on the disc or on its perimeter)
        self._reach = [(t.center[0], t.center[1], ring_radius(TargetEstimate(*t.center, t.radius, 0.0), bp)
                        + bp.robot_radius) for t in scenario.targets]
        # the arena every robot knows, as the robot node gives it (arena_width, arena_height)
        arena = MapBounds(0.0, 0.0, scenario.arena.width, scenario.arena.height)
        self.assemblies: dict[int, SelfAssembly] = ({rid: SelfAssembly(rid, ap, arena) for rid in ids}
                                                    if assemble else {})
        controllers = {rid: Controller(rid, bp, np.random.default_rng([seed, rid]), assembly=self.assemblies.get(rid),
                                       arena=arena) for rid in ids}
        self.bodies = WorldBodies(self.world, self.params.control_period, np.random.default_rng(seed),
                                  self.params.cliff)
        self.loop = SimLoop(self.bodies, controllers, self.params.comm_range)
        self.max_links = 0
        self.reached: dict[int, float] = {}  # robot -> sim time it first reached a target (disc or ring)
        self.stood: dict[int, float] = {}  # robot -> sim time it first stood on the target disc
        self.crossed_at: dict[int, float] = {}  # robot -> sim time its centre first got past the gap
        self._edge = self.far_edge() + self.world.params.robot_radius

    @property
    def t(self) -> float:
        return self.world.sim_time

    @property
    def controllers(self) -> dict[int, Controller]:
        return self.loop.controllers

    def remove(self, robot_id: int) -> None:
        """The robot disappears for good (its node died): its body and links go."""
        self.world.remove_robot(robot_id)
        self.loop.remove(robot_id)
        self.assemblies.pop(robot_id, None)

    def stop(self, robot_id: int) -> None:
        """The robot's controller stops (its node died) but its body stays: with no more commands the world
        brakes it after cmd_timeout, as the world node does for a robot process that was killed."""
        self.loop.remove(robot_id)
        self.assemblies.pop(robot_id, None)

    def close(self) -> None:
        self.world.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- one control tick ------------------------------------------------------------------------
    def tick(self) -> None:
        w = self.world
        self.loop.step()
        self.max_links = max(self.max_links, len(w.links()))
        for rid in w.robot_ids:
            x, y = w.ground_truth(rid)[:2]
            if rid not in self.stood and w.ground(rid):
                self.stood[rid] = w.sim_time
            if rid not in self.reached and any(math.hypot(x - cx, y - cy) <= reach for cx, cy, reach in self._reach):
                self.reached[rid] = w.sim_time
            if rid not in self.crossed_at and x > self._edge:
                self.crossed_at[rid] = w.sim_time

    # -- measurement (ground truth) --------------------------------------------------------------
    def far_edge(self) -> float:
        """x of the far side of the terrain to cross: a gap's far edge, or a ramp's crest (axis x)."""
        zones = self.world.scenario.terrain.difficult_zones
        edges = [z.center[0] + z.width / 2 for z in zones if getattr(z, "kind", "") == "gap"]
        edges += [z.center[0] + z.length / 2 for z in zones if getattr(z, "kind", "") == "slope"
                  and getattr(z, "axis", "x") == "x"]
        return max(edges, default=math.inf)

    def result(self, need: int) -> HarnessResult:
        w, b = self.world, self.bodies
        ids = list(w.robot_ids)
        at = sorted(self.reached)
        edge = self.far_edge()
        done = len(at) >= need
        across = sorted(self.crossed_at.values())
        return HarnessResult(success=done, time=sorted(self.reached.values())[need - 1] if done else w.sim_time,
                         cross_time=across[need - 1] if len(across) >= need else math.nan,
                         found_time=min(self.stood.values(), default=math.nan),
                         at_target=at, on_target=sorted(self.stood),
                         crossed=[rid for rid in ids if w.ground_truth(rid)[0] > edge + w.params.robot_radius],
                         in_gap=[rid for rid in ids if w.position3(rid)[2] < -0.02],
                         attach_ok=b.attach_ok, attach_refused=b.attach_refused, detach_ok=b.detach_ok,
                         max_links=self.max_links,
                         phases={rid: (self.assemblies[rid].phase.value if rid in self.assemblies else "-")
                                 for rid in ids})

    def run(self, until: float, need: int) -> HarnessResult:
        """Tick until `need` robots have reached the target (disc or ring) or sim time `until`."""
        while self.world.sim_time < until:
            self.tick()
            if len(self.reached) >= need:
                break
        return self.result(need)
