"""The experiment's measurement, pure (ARGoS' loop functions): ground truth in, ordering factor and |V| out, a
time series, who learned the target how, trajectories and the union of every deposit heard. Its rclpy host,
which feeds it what the world and the robots publish, is collabots_ros/nodes/measure.py.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from collabots_ros.core.pheromone import PheromoneTable
from collabots_ros.metrics.formation import (
    mean_speed,
    mean_velocity_magnitude,
    ordering_factor,
)


@dataclass(frozen=True)
class Topology:
    """The desired topology: an evenly spaced ring around the target area."""
    cx: float
    cy: float
    radius: float
    tolerance_r: float
    tolerance_angle_frac: float  # of the expected spacing 2*pi/N
    v_max: float                 # for |V| normalised to the robots' top speed (the paper's scale)

    def delta(self, xy: np.ndarray) -> float:
        n = len(xy)
        return ordering_factor(xy, (self.cx, self.cy), self.radius, self.tolerance_r,
                               self.tolerance_angle_frac * 2 * math.pi / n)


@dataclass
class Sample:
    t: float
    delta: float
    v_mag: float        # |sum v_i / N| [m/s]
    v_norm: float       # the same over v_max
    speed: float        # mean |v_i| [m/s]
    speed_norm: float   # the same over v_max
    n: int


@dataclass
class Measurement:
    topology: Topology
    samples: list[Sample] = field(default_factory=list)
    layers: dict[int, int] = field(default_factory=dict)
    sim_time: float = 0.0
    rtf: float = 0.0
    robots_active: int = 0
    links: int = 0
    first_on_target: float | None = None
    formed_at: float | None = None
    # how each robot first learned where the target is (the relay-only check; see learned())
    known_since: dict[int, float] = field(default_factory=dict)
    learned_how: dict[int, dict] = field(default_factory=dict)
    history: list[tuple[float, dict[int, tuple[float, float]]]] = field(default_factory=list)
    final_positions: dict[int, tuple[float, float]] = field(default_factory=dict)
    ever_on_target: set[int] = field(default_factory=set)  # robots whose ground sensor read the area
    _pending: dict[int, tuple] = field(default_factory=dict)
    # for the run's arena picture (collabots_ros.viz.arena): (t, x, y, layer) per robot, links
    trajectories: dict[int, list[tuple[float, float, float, int]]] = field(default_factory=dict)
    link_pairs: list[tuple[int, int]] = field(default_factory=list)
    pose_links: dict[int, tuple[int, ...]] = field(default_factory=dict)  # robot -> links its RobotState names
    ever_linked: set[tuple[int, int]] = field(default_factory=set)
    last_heard: dict[int, float] = field(default_factory=dict)  # robot -> sim time of its last RobotState
    # every deposit heard, merged once and evaporated on sim time: the union of the robots' tables (pheromone.png)
    pheromone: PheromoneTable = field(default_factory=lambda: PheromoneTable(owner="measure"))
    _evaporated_at: float = 0.0
    # a plug-in's metric (metrics/patterns.PatternMeter; None: the paper's only), and what each robot's
    # RobotState last advertised as its target (a decision's opinion)
    pattern: object | None = None
    opinions: dict[int, tuple[float, float]] = field(default_factory=dict)

    def evaporate_to(self, t: float) -> None:
        if t > self._evaporated_at:
            self.pheromone.evaporate(t - self._evaporated_at)
            self._evaporated_at = t

    def heard_from(self, rid: int, t: float | None = None) -> None:
        """A RobotState of rid, stamped t (sim s; None: now). The stamp, not the world's status (1 Hz), dates it."""
        t = self.sim_time if t is None else t
        self.last_heard[rid] = max(t, self.last_heard.get(rid, t))

    def silent(self, ids, after: float) -> list[int]:
        """The robots of ids whose last RobotState (or the clock's start) is more than `after` sim s old."""
        return sorted(i for i in ids if self.sim_time - self.last_heard.get(i, 0.0) > after)

    def trace(self, t: float, pos: dict[int, tuple[float, float]]) -> None:
        for rid, (x, y) in pos.items():
            if math.isfinite(x) and math.isfinite(y):
                self.trajectories.setdefault(rid, []).append((t, float(x), float(y), self.layers.get(rid, -1)))

    def remember_positions(self, t: float, pos: dict[int, tuple[float, float]], keep: float = 3.0) -> None:
        self.history.append((t, pos))
        while self.history and self.history[0][0] < t - keep:
            self.history.pop(0)

    def learned(self, rid: int, t: float, on_target: bool, comm_range: float, window: float = 1.5,
                slack: float = 0.5) -> None:
        """Robot rid reports the target for the first time at t: by itself (its ground sensor found it), or
        from someone who knew it by t (+ slack: poses arrive at 5 Hz, so the informer's own report may
        reach us just after the relay's) and was within comm_range during the last `window` s."""
        if rid in self.known_since:
            return
        self.known_since[rid] = t
        self._pending[rid] = (t, bool(on_target), comm_range, slack,
                              [pos for th, pos in self.history if th >= t - window])
        self.learned_how.update(self._judge())

    def _judge(self) -> dict[int, dict]:
        out = {}
        for rid, (t, by_itself, comm_range, slack, hist) in self._pending.items():
            informers = [j for j, tj in self.known_since.items() if j != rid and tj <= t + slack]
            nearest = min((math.dist(pos[rid], pos[j]) for pos in hist if rid in pos
                           for j in informers if j in pos), default=math.inf)
            out[rid] = {"t": t, "by_itself": by_itself, "nearest_informer": nearest,
                        "in_range": nearest <= comm_range}
        return out

    def add(self, t: float, xy: np.ndarray, vxy: np.ndarray, formed_delta: float) -> Sample | None:
        if len(xy) == 0:
            return None
        d = self.topology.delta(xy)
        vm, sp, v_max = mean_velocity_magnitude(vxy), mean_speed(vxy), self.topology.v_max
        s = Sample(t, d, vm, vm / v_max, sp, sp / v_max, len(xy))
        self.samples.append(s)
        if self.formed_at is None and d >= formed_delta:
            self.formed_at = t
        return s

    @property
    def last(self) -> Sample | None:
        return self.samples[-1] if self.samples else None

    def layer_counts(self) -> dict[int, int]:
        counts: dict[int, int] = {}
        for layer in self.layers.values():
            counts[layer] = counts.get(layer, 0) + 1
        return counts
