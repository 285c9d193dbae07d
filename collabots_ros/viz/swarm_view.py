"""What an onlooker knows of the swarm: the last ground truth, each robot's reported layer and links, the
chirp relays of the last second and the pheromone the swarm has laid (every deposit merged once).

Fed by the markers node (and by tests) from plain values; no rclpy. Nothing here is ever sent to a
robot. Values that are not finite or absurd are rejected and counted, the rest goes on.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from collabots_ros.core.pheromone import Deposit, PheromoneParams, PheromoneTable
from collabots_ros.core.topomap import TopologicalMap
from collabots_ros.trust.neighbourhood import Limits


@dataclass(frozen=True)
class RobotPose:
    x: float  # m, world frame
    y: float  # m
    yaw: float  # rad, counter-clockwise from +x


@dataclass(frozen=True)
class RelaySegment:
    """One hop of a chirp: from the copy it most likely heard (the nearest earlier hop) to its relay."""
    t: float
    x0: float
    y0: float
    x1: float
    y1: float
    kind: int


@dataclass
class ChirpTrail:
    """Copies of each call (origin, seq) by hop, and the relay segments they imply, kept for `lifetime` s."""
    lifetime: float = 1.0
    memory: float = 5.0  # s a call's copies are kept to find the parent of a later hop
    copies: dict[tuple[int, int], list[tuple[int, float, float, float]]] = field(default_factory=dict)
    segments: list[RelaySegment] = field(default_factory=list)

    def add(self, t: float, x: float, y: float, origin: int, seq: int, hops: int, kind: int) -> RelaySegment | None:
        key = (origin, seq)
        seen = self.copies.setdefault(key, [])
        seg = None
        earlier = [c for c in seen if c[0] < hops]
        if hops > 0 and earlier:
            # the relay heard one of the previous hop's copies: take the nearest of the closest hop count
            best_hop = max(c[0] for c in earlier)
            _, px, py, _ = min((c for c in earlier if c[0] == best_hop),
                               key=lambda c: math.hypot(c[1] - x, c[2] - y))
            seg = RelaySegment(t, px, py, x, y, kind)
            self.segments.append(seg)
        seen.append((hops, x, y, t))
        return seg

    def expire(self, t: float) -> None:
        self.segments = [s for s in self.segments if t - s.t <= self.lifetime and s.t <= t + self.lifetime]
        for key in [k for k, cs in self.copies.items() if all(t - c[3] > self.memory for c in cs)]:
            del self.copies[key]


@dataclass
class SwarmView:
    arena_width: float
    arena_height: float
    limits: Limits = field(default_factory=Limits)  # ids and positions beyond these are rejected, as a robot does
    map_spacing: float = 0.5
    evaporation_period: float = 1.0
    chirp_lifetime: float = 1.0
    t: float = 0.0
    robots: dict[int, RobotPose] = field(default_factory=dict)
    layers: dict[int, int] = field(default_factory=dict)
    links: dict[int, tuple[int, ...]] = field(default_factory=dict)
    rejected: int = 0

    def __post_init__(self) -> None:
        # the same map the robots build from the arena's extent (nodes/robot.py)
        self.topomap = TopologicalMap.grid(0.0, 0.0, self.arena_width, self.arena_height, self.map_spacing)
        self.pheromone = PheromoneTable(PheromoneParams(evaporation_period=self.evaporation_period),
                                        owner="onlooker")
        self.chirps = ChirpTrail(lifetime=self.chirp_lifetime)
        self._evaporated_to: float | None = None

    def _valid_id(self, rid: int) -> bool:
        return 0 <= rid <= self.limits.max_robot_id

    def _valid_xy(self, *values: float) -> bool:
        return all(math.isfinite(v) and abs(v) <= self.limits.position_limit for v in values)

    def update_truth(self, t: float, ids, xs, ys, yaws) -> None:
        if not math.isfinite(t) or not (len(ids) == len(xs) == len(ys) == len(yaws)):
            self.rejected += 1
            return
        robots = {}
        for rid, x, y, yaw in zip(ids, xs, ys, yaws):
            rid = int(rid)
            if not (self._valid_id(rid) and self._valid_xy(x, y) and math.isfinite(yaw)):
                self.rejected += 1
                continue
            robots[rid] = RobotPose(float(x), float(y), float(yaw))
        self.robots = robots
        self.t = float(t)
        self._evaporate(self.t)
        self.chirps.expire(self.t)

    def update_pose(self, rid: int, layer: int, links) -> None:
        if not self._valid_id(int(rid)) or not 0 <= int(layer) < 256:
            self.rejected += 1
            return
        self.layers[int(rid)] = int(layer)
        self.links[int(rid)] = tuple(int(j) for j in links if self._valid_id(int(j)) and int(j) != int(rid))

    def add_chirp(self, t: float, x: float, y: float, origin: int, seq: int, hops: int, kind: int) -> None:
        if not (math.isfinite(t) and self._valid_xy(x, y) and self._valid_id(int(origin))):
            self.rejected += 1
            return
        self.chirps.add(float(t), float(x), float(y), int(origin), int(seq), int(hops), int(kind))

    def add_deposit(self, deposit_id: str, sender: int, edge_from, edge_to, amounts, hops: int) -> None:
        n = self.topomap.n_places
        edges = list(zip((int(a) for a in edge_from), (int(b) for b in edge_to)))
        if (len(edges) != len(amounts) or any(not (0 <= a < n and 0 <= b < n) or a == b for a, b in edges)
                or any(not (math.isfinite(s) and 0.0 < s <= 1.0) for s in amounts)):
            self.rejected += 1
            return
        dep = Deposit(deposit_id=str(deposit_id), sender=str(sender), edges=edges,
                      amounts=[float(s) for s in amounts], hops=float(hops))
        self.pheromone.merge(dep)  # relayed copies are duplicates: merged once, the table counts them

    def _evaporate(self, t: float) -> None:
        if self._evaporated_to is None or t < self._evaporated_to:
            self._evaporated_to = t  # first sample, or the clock went back (a replay restarted)
            return
        dt = t - self._evaporated_to
        if dt > 0:
            self.pheromone.evaporate(dt)
            self._evaporated_to = t

    def link_pairs(self) -> list[tuple[int, int]]:
        """Links both ends can be drawn for, each once (either end's report is enough)."""
        pairs = {(min(i, j), max(i, j)) for i, js in self.links.items() for j in js}
        return sorted(p for p in pairs if p[0] in self.robots and p[1] in self.robots)

    def pheromone_edges(self, threshold: float) -> list[tuple[float, float, float, float, float]]:
        """(x0, y0, x1, y1, tau / tau_max) of every edge whose strength is at least `threshold`."""
        p = self.pheromone.params
        out = []
        for (i, j), tau in sorted(self.pheromone.as_dict().items()):
            s = tau / p.tau_max
            if s >= threshold and tau > p.tau_min:
                (x0, y0), (x1, y1) = self.topomap.position(i), self.topomap.position(j)
                out.append((x0, y0, x1, y1, s))
        return out
