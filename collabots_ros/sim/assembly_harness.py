"""A no-ROS harness: N robots with a simple light-approach behaviour plus layer 5 (SelfAssembly) in the
real pybullet World. For tests and benchmarks of self-assembly on a gap.

Per control tick (10 Hz) it does what the robot and world nodes do over ROS, with one tick of latency:
sensors -> Perception (odometry, proximity from the body centre, light, ground), RobotStates and chirps
heard from robots within comm_range last tick, layer 5 first then the approach; link requests go to
World.attach / World.detach and the answer back to SelfAssembly.link_result; commands to set_command.
Ground truth is used only for the measurement (RunResult), never by a robot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from collabots_ros.behaviour.assembly import AssemblyNeighbour, AssemblyParams, LightSlope, Phase, SelfAssembly
from collabots_ros.behaviour.layers import Memory, Wish
from collabots_ros.behaviour.perception import ChirpHeard, ChirpOut, Layer, Perception
from collabots_ros.behaviour.perimeter import wrap
from collabots_ros.sim.physics import World, WorldParams
from collabots_ros.sim.scenario import Scenario

__all__ = ["HarnessParams", "Phototaxis", "RunResult", "AssemblyHarness", "gap_scenario"]

GAP_YAML = Path(__file__).resolve().parents[2] / "config" / "scenarios" / "gap.yaml"
_RAY_OFFSET = 0.002  # the world's rays start 2 mm outside the hull


def gap_scenario(count: int, seed: int, path: Path = GAP_YAML, start_radius: float | None = None) -> Scenario:
    """gap.yaml with another robot count and seed (the seed moves the sampled starts and headings)."""
    if count < 1:
        raise ValueError(f"gap_scenario: count must be >= 1 (got {count})")
    d = yaml.safe_load(Path(path).read_text())
    d["seed"], d["robots"]["count"] = int(seed), int(count)
    if start_radius is not None:
        d["robots"]["start"]["radius"] = float(start_radius)
    return Scenario.from_dict(d, source=f"{Path(path).name} (count {count}, seed {seed})")


@dataclass(frozen=True)
class HarnessParams:
    control_period: float = 0.1  # s, 10 Hz like the robot node
    comm_range: float = 4.0  # m, RobotState and chirps are heard within this distance
    approach_speed: float = 0.2  # m/s
    k_heading: float = 2.0
    weave: float = 0.35  # rad: heading weave, so the own light samples span both directions
    weave_period: float = 5.0  # s
    avoid_distance: float = 0.15  # m clearance where the approach starts slowing
    stop_distance: float = 0.03  # m clearance where it stops
    k_avoid: float = 1.5  # rad/s of turn away from the nearest thing ahead, at contact
    settle_time: float = 1.5  # s a robot keeps driving once on the disc, so it does not block the disc's edge
    follow_gap: float = 0.0  # m; > 0: keep this far behind any heard robot ahead along the light (a scout leads)
    cliff: bool = True  # robots carry the world's cliff (drop) sensor; False: no cliff sensor (nan)

    def __post_init__(self) -> None:
        for name in ("control_period", "comm_range", "approach_speed", "weave_period", "avoid_distance"):
            if not getattr(self, name) > 0:
                raise ValueError(f"HarnessParams.{name}: must be > 0 (got {getattr(self, name)!r})")
        if not 0 <= self.stop_distance < self.avoid_distance:
            raise ValueError(f"HarnessParams.stop_distance: must be in [0, avoid_distance) (got {self.stop_distance!r})")


@dataclass
class Phototaxis:
    """Stand-in for layers 1-2: drive up the light slope (own + heard samples), weaving; slow before
    anything ahead. It cannot see a drop: its rays are horizontal."""

    params: HarnessParams
    phase: float = 0.0  # weave phase of this robot
    slope: LightSlope = field(default_factory=lambda: LightSlope(min_samples=8, drop_repeats=False))
    on_since: float = math.nan  # sim time the ground sensor started reading the disc

    def propose(self, p: Perception, m: Memory) -> Wish:
        hp = self.params
        self.slope.add(p.t, p.x, p.y, p.light)
        for n in m.neighbours:
            self.slope.add(n.stamp, n.x, n.y, n.fitness)
        if not p.on_target:
            self.on_since = math.nan
        elif not math.isfinite(self.on_since):
            self.on_since = p.t
        if p.on_target and p.t - self.on_since >= hp.settle_time:
            return Wish(0.0, 0.0)  # the ground sensor reads the proper area: stay (after making room)
        h = self.slope.heading(p.t)
        h = p.yaw if not math.isfinite(h) else h
        h += hp.weave * math.sin(2 * math.pi * p.t / hp.weave_period + self.phase)
        err = wrap(h - p.yaw)
        v = hp.approach_speed * max(math.cos(err), 0.0)
        if hp.follow_gap > 0 and math.isfinite(h):
            # caution on unknown terrain: only the front-most robot explores, the others stay follow_gap behind
            ux, uy = math.cos(h), math.sin(h)
            ahead = [(n.x - p.x) * ux + (n.y - p.y) * uy for n in m.neighbours]
            lead = max(ahead, default=-math.inf)
            if lead > -hp.follow_gap / 2:
                v *= max(0.0, min(1.0, (hp.follow_gap - lead) / (hp.follow_gap / 2)))
        return Wish(v, max(-1.5, min(1.5, hp.k_heading * err)))


def protect(w: Wish, p: Perception, m: Memory, hp: HarnessParams, radius: float) -> Wish:
    """Scale forward speed by the clearance ahead (rays and heard robots within 1 rad of the travel) and turn
    away from the nearest such obstacle's side, harder when closer (as layer 0's filter does)."""
    if w.v == 0.0:
        return w
    ahead = 0.0 if w.v > 0 else math.pi
    clear, bearing = math.inf, 0.0
    for rng, ang in zip(p.ranges.tolist(), p.ray_angles.tolist()):
        off = wrap(ang - ahead)
        if rng < p.range_max and abs(off) <= 1.0 and rng - radius < clear:
            clear, bearing = rng - radius, off
    for n in m.neighbours:
        b = wrap(math.atan2(n.y - p.y, n.x - p.x) - p.yaw - ahead)
        if abs(b) <= 1.0 and math.hypot(n.x - p.x, n.y - p.y) - 2 * radius < clear:
            clear, bearing = math.hypot(n.x - p.x, n.y - p.y) - 2 * radius, b
    if clear >= hp.avoid_distance:
        return w
    scale = max(0.0, min(1.0, (clear - hp.stop_distance) / (hp.avoid_distance - hp.stop_distance)))
    side = (-1.0 if bearing >= 0.0 else 1.0) * (1.0 if w.v > 0 else -1.0)
    turn = hp.k_avoid * (1.0 - max(0.0, clear) / hp.avoid_distance)
    return Wish(w.v * scale, max(-1.5, min(1.5, w.omega + side * turn)))


@dataclass
class Agent:
    robot_id: int
    approach: Phototaxis
    assembly: SelfAssembly | None
    memory: Memory
    state: AssemblyNeighbour | None = None  # what it published last tick
    outbox: list[ChirpOut] = field(default_factory=list)
    layer: int = int(Layer.GUIDED)


@dataclass
class RunResult:
    success: bool
    time: float  # sim s when the need-th robot reached the target (or the end of the run)
    cross_time: float  # sim s when the need-th robot got past the gap (nan if fewer did)
    on_target: list[int]  # robots that reached the target disc (ground sensor) at some time
    crossed: list[int]  # robots whose centre is past the gap's far edge
    in_gap: list[int]  # robots below the ground (fell into the trench)
    attach_ok: int
    attach_refused: int
    detach_ok: int
    max_links: int
    phases: dict[int, str]


class AssemblyHarness:
    """Runs the robots of a scenario (World from pybullet) with or without layer 5."""

    def __init__(self, scenario: Scenario, *, assemble: bool = True, seed: int = 0,
                 world_params: WorldParams | None = None, assembly_params: AssemblyParams | None = None,
                 params: HarnessParams | None = None) -> None:
        self.params = params if params is not None else HarnessParams()
        self.world = World(scenario, world_params)
        self.rng = np.random.default_rng(seed)
        ids = self.world.spawn_robots()
        self.world.step(round(0.2 / self.world.params.time_step))  # settle onto the terrain
        self.per_tick = max(1, round(self.params.control_period / self.world.params.time_step))
        ap = assembly_params if assembly_params is not None else AssemblyParams(
            robot_radius=self.world.params.robot_radius, contact_range=self.world.contact_range())
        self.agents: dict[int, Agent] = {
            rid: Agent(rid, Phototaxis(self.params, phase=float(self.rng.uniform(0, 2 * math.pi))),
                       SelfAssembly(rid, ap) if assemble else None, Memory(robot_id=rid))
            for rid in ids}
        self.attach_ok = self.attach_refused = self.detach_ok = 0
        self.max_links = 0
        self.refusals: list[str] = []
        self.reached: dict[int, float] = {}  # robot -> sim time it first stood on the target disc
        self.crossed_at: dict[int, float] = {}  # robot -> sim time its centre first got past the gap
        self._edge = self.far_edge() + self.world.params.robot_radius

    @property
    def t(self) -> float:
        return self.world.sim_time

    def remove(self, robot_id: int) -> None:
        """The robot disappears for good (its node died): its body and links go."""
        self.world.remove_robot(robot_id)
        del self.agents[robot_id]

    def close(self) -> None:
        self.world.close()

    def __enter__(self) -> "AssemblyHarness":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- one control tick ------------------------------------------------------------------------
    def tick(self) -> None:
        w, hp, t = self.world, self.params, self.world.sim_time
        ids = list(self.agents)
        if not ids:
            w.step(self.per_tick)
            return
        r = w.params.robot_radius
        scans = w.proximity_many(ids, self.rng) + r + _RAY_OFFSET
        range_max = r + _RAY_OFFSET + w.params.proximity_range
        drops = w.cliff_many(ids) if hp.cliff else np.full(len(ids), math.nan)
        truth = {rid: w.ground_truth(rid)[:2] for rid in ids}  # the radio medium's range check only
        sent = [(a.robot_id, a.state, a.outbox) for a in self.agents.values()]
        for k, rid in enumerate(ids):
            a = self.agents[rid]
            x, y, yaw, vx, vy, wz = w.odometry(rid, self.rng)
            heard = [(s, st, out) for s, st, out in sent if s != rid
                     and math.dist(truth[s], truth[rid]) <= hp.comm_range]
            chirps = [ChirpHeard(sender=s, origin=c.origin, kind=c.kind, x=st.x, y=st.y, target_x=c.target_x,
                                 target_y=c.target_y, target_radius=c.target_radius, strength=c.strength,
                                 hops=c.hops, seq=c.seq, stamp=t - hp.control_period)
                      for s, st, out in heard if st is not None for c in out]
            p = Perception(t=t, x=x, y=y, yaw=yaw, vx=vx, vy=vy, omega=wz, ranges=scans[k],
                           ray_angles=np.asarray(w.ray_angles), range_max=range_max, light=w.light(rid, self.rng),
                           on_target=w.ground(rid), cliff=float(drops[k]), chirps=chirps)
            a.memory.neighbours = [st for _, st, _ in heard if st is not None]
            wish, layer = None, int(Layer.GUIDED)
            if a.assembly is not None:
                wish = a.assembly.propose(p, a.memory)
                if wish is not None:
                    layer = int(Layer.ASSEMBLY)
            base = a.approach.propose(p, a.memory)  # runs every tick (keeps its samples current)
            if wish is None:
                wish = protect(base, p, a.memory, hp, r)
            elif a.assembly is not None and a.assembly.phase is Phase.GOTO:
                wish = protect(wish, p, a.memory, hp, r)
            w.set_command(rid, wish.v, wish.omega)
            links, vote = a.assembly.advertised() if a.assembly is not None else ((), math.nan)
            a.state = AssemblyNeighbour(robot_id=rid, x=x, y=y, vx=vx, vy=vy, layer=layer, stamp=t,
                                        fitness=p.light, links=links, heading_vote=vote)
            a.outbox = list(a.assembly.outbox) if a.assembly is not None else []
            a.layer = layer
            if a.assembly is not None:
                self._links(a.assembly)
        self.max_links = max(self.max_links, len(w.links()))
        w.step(self.per_tick)
        for rid in self.agents:
            if rid not in self.reached and w.ground(rid):
                self.reached[rid] = w.sim_time
            if rid not in self.crossed_at and w.ground_truth(rid)[0] > self._edge:
                self.crossed_at[rid] = w.sim_time

    def _links(self, s: SelfAssembly) -> None:
        """Execute the robot's link requests at the world (the /world/link service over ROS)."""
        for other, attach in s.link_requests:
            if attach:
                ok, reason = self.world.attach(s.robot_id, other)
                self.attach_ok += ok
                self.attach_refused += not ok
                if not ok:
                    self.refusals.append(reason)
            else:
                ok = self.world.detach(s.robot_id, other)
                self.detach_ok += ok
            s.link_result(other, attach, ok)

    # -- measurement (ground truth) --------------------------------------------------------------
    def far_edge(self) -> float:
        gaps = [z for z in self.world.scenario.terrain.difficult_zones if getattr(z, "kind", "") == "gap"]
        return max((z.center[0] + z.width / 2 for z in gaps), default=math.inf)

    def result(self, need: int) -> RunResult:
        w, ids = self.world, list(self.agents)
        on = sorted(self.reached)
        edge = self.far_edge()
        done = len(on) >= need
        across = sorted(self.crossed_at.values())
        return RunResult(success=done, time=sorted(self.reached.values())[need - 1] if done else w.sim_time,
                         cross_time=across[need - 1] if len(across) >= need else math.nan,
                         on_target=on,
                         crossed=[rid for rid in ids if w.ground_truth(rid)[0] > edge + w.params.robot_radius],
                         in_gap=[rid for rid in ids if w.position3(rid)[2] < -0.02],
                         attach_ok=self.attach_ok, attach_refused=self.attach_refused, detach_ok=self.detach_ok,
                         max_links=self.max_links,
                         phases={rid: (a.assembly.phase.value if a.assembly else "-") for rid, a in self.agents.items()})

    def run(self, until: float, need: int) -> RunResult:
        """Tick until `need` robots are on the target disc or sim time `until`."""
        while self.world.sim_time < until:
            self.tick()
            if len(self.reached) >= need:
                break
        return self.result(need)
