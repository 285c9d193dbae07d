"""The experiment's measurement (ARGoS' loop functions): ground truth in, ordering factor and |V| out.

It listens to /world/ground_truth (which no robot reads), /world/status and the layers robots publish
on /swarm/pose, and keeps a time series. Nothing it computes is ever sent to a robot.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from collabots_msgs.msg import (
    PheromoneDeposit,
    RobotState,
    Step,
    StepCommand,
    SwarmGroundTruth,
    WorldStatus,
)
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64

from collabots_ros.core.pheromone import PheromoneParams, PheromoneTable
from collabots_ros.metrics.formation import (
    mean_speed,
    mean_velocity_magnitude,
    ordering_factor,
)
from collabots_ros.trust.neighbourhood import Limits
from collabots_ros.lockstep import OBSERVER, Inbox
from collabots_ros.nodes.convert import deposit_from_msg
from collabots_ros.trust.signing import auth_reject_reason, lockstep_reject_reason, sign, stamp_seconds
from collabots_ros.trust.plausibility import deposit_reject_reason, state_reject_reason
from collabots_ros.nodes.guard import CallbackGuard
from collabots_ros.nodes.lockstep import COMMAND_QOS, COMMAND_TOPIC, STEP_QOS, STEP_TOPIC, SWARM_DEPTH, poll_until
from collabots_ros.nodes.polled import Polled, polled_subscription, take_raw
from collabots_ros.trust.swarm_key import Freshness, SwarmKey
from collabots_ros.wire import NS, stamp_ns

ORDERING_TOPIC = "/swarm/measure/ordering_factor"  # std_msgs/Float64: Δ
VELOCITY_TOPIC = "/swarm/measure/velocity"  # std_msgs/Float64: |V| / v_max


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


class MeasureNode(Node):
    def __init__(self, topology: Topology, formed_delta: float, exclude: set[int] | None = None,
                 comm_range: float = 1.5, pheromone: PheromoneParams | None = None, n_places: int = 0,
                 limits: Limits | None = None, lockstep: bool = False,
                 on_sample: Callable[[Sample], tuple[list[int], bool]] | None = None,
                 swarm_key: SwarmKey | None = None, key_window: float = 5.0, **node_kwargs):
        """n_places: the robots' topological map's size (deposits naming other places are rejected; 0: any);
        limits: what a plausible RobotState or deposit is, as the robots check it. on_sample: called with every
        ground-truth sample once it is taken (the launcher's loop functions); returns the robots that leave the
        run now and whether it ends. lockstep: this node is the world's observer (docs/lockstep.md): it takes
        each period's ground truth, and the RobotStates and deposits published before it, in their fixed order,
        then answers the world with on_sample's verdict. swarm_key: the robots' key (docs/security.md): a
        RobotState or deposit that does not verify, or is stamped outside key_window sim s of this node's
        clock, is refused and counted as the robots refuse it, so a forgery fools neither the liveness watch
        nor the results."""
        super().__init__("measure", **node_kwargs)
        self.comm_range = comm_range
        self.n_places = n_places if n_places > 0 else 2**32
        self.limits = limits or Limits()
        self.rejected: dict[str, int] = {}  # reason -> inputs refused (as the robots check them, or a callback error)
        self.swarm_key, self.freshness = swarm_key, Freshness(key_window)
        self.now = 0.0  # sim s: the replay window's clock (the world's status, or the lockstep period)
        g = CallbackGuard(lambda text: self.get_logger().error(text) if self.context.ok() else None,
                          self._reject).wrap
        self.m = Measurement(topology, pheromone=PheromoneTable(pheromone, owner="measure"))
        self.formed_delta = formed_delta
        self.exclude = exclude if exclude is not None else set()  # robots known dead (fault runs)
        self.bodies: set[int] = set()  # robot ids the world has bodies for: anything else is not a robot
        self.on_sample = on_sample
        self.lockstep = lockstep
        self.step_period = -1  # the last period the world announced (lockstep)
        self.period = -1  # the last period this observer answered (lockstep)
        self.create_subscription(WorldStatus, "/world/status", g(self._on_status), 10)
        if lockstep:
            group = Polled()
            deep = QoSProfile(depth=SWARM_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
            self.truth_sub = polled_subscription(self, group, SwarmGroundTruth, "/world/ground_truth",
                                                 QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE))
            self.swarm_subs = [polled_subscription(self, group, RobotState, "/swarm/pose", deep),
                               polled_subscription(self, group, PheromoneDeposit, "/swarm/pheromone", deep)]
            self.inbox: Inbox | None = None
            self.answer = self.create_publisher(StepCommand, COMMAND_TOPIC, COMMAND_QOS)
            self.create_subscription(Step, STEP_TOPIC, g(self._on_step, "step"), STEP_QOS)
            self.next_period = 0
            self.gaps = 0
        else:
            self.create_subscription(SwarmGroundTruth, "/world/ground_truth", g(self._on_truth), 10)
            self.create_subscription(RobotState, "/swarm/pose", g(self._on_pose),
                                     QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT))
            self.create_subscription(PheromoneDeposit, "/swarm/pheromone", g(self._on_deposit),
                                     QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE))
        # Δ and |V|/v_max as topics, for Foxglove's plots and the bag (config/foxglove/swarm.json)
        self.delta_pub = self.create_publisher(Float64, ORDERING_TOPIC, 10)
        self.v_pub = self.create_publisher(Float64, VELOCITY_TOPIC, 10)

    # --- lockstep: the world's observer ------------------------------------------------------------
    def _on_step(self, m: Step) -> None:
        if reason := lockstep_reject_reason(self.swarm_key, m):  # not the world's
            self._reject(reason)
            return
        if m.announce:
            if (OBSERVER not in m.ready_ids and self.truth_sub.get_publisher_count() >= 1
                    and all(sub.get_publisher_count() >= len(m.robot_ids) for sub in self.swarm_subs)):
                self.answer.publish(sign(self.swarm_key, StepCommand(robot_id=OBSERVER, phase=StepCommand.READY)))
            return
        self.step_period = max(self.step_period, int(m.period))  # the launcher kills a leaver once it is past
        if m.stop or not m.observe or m.period < self.next_period:
            return
        k, t_ns = int(m.period), m.header.stamp.sec * NS + m.header.stamp.nanosec
        self.next_period = k + 1
        self.now = t_ns / NS
        if self.inbox is None:
            self.inbox = Inbox(max(t_ns // max(k, 1), 1))
        truth: list[SwarmGroundTruth] = []
        totals = [(s, 0, d) for s, d in zip(m.states_sent, m.deposits_sent)]  # it takes no chirps

        def complete() -> bool:
            if not truth and (got := self._take_truth(t_ns)) is not None:
                truth.append(got)
            for topic, sub, msg_type in ((0, self.swarm_subs[0], RobotState), (2, self.swarm_subs[1], PheromoneDeposit)):
                while (data := take_raw(sub, msg_type)) is not None:
                    if not self.inbox.add(topic, data):
                        self._reject("stamped outside the lockstep periods")  # as the robots count it
            return bool(truth) and not self.inbox.missing(list(m.counted_ids), totals)
        if not poll_until(complete, time.monotonic() + 10.0):
            self.gaps += 1
            self.get_logger().warning(f"lockstep period {k}: went on without all of its inputs")
        for h in self.inbox.due(t_ns):
            msg_type = RobotState if h.topic == 0 else PheromoneDeposit
            try:
                msg = deserialize_message(h.data, msg_type)
            except Exception:  # noqa: BLE001 - a malformed sample
                self._reject("malformed sample")
                continue
            (self._on_pose if h.topic == 0 else self._on_deposit)(msg)
        remove, stop = [], False
        self.period = k  # the period the verdict below answers
        if truth:
            remove, stop = self._on_truth(truth[0]) or ([], False)
        self.answer.publish(sign(self.swarm_key, StepCommand(robot_id=OBSERVER, period=k, phase=StepCommand.COMMAND,
                                                             remove_ids=[int(r) for r in remove], stop=bool(stop))))

    def leave(self, ids: list[int]) -> None:
        """Lockstep: robots that are gone (a process that died) leave the run now; the world waits for them no
        longer. Without lockstep nothing waits for them anyway."""
        if self.lockstep and ids:
            self.answer.publish(sign(self.swarm_key, StepCommand(robot_id=OBSERVER, phase=StepCommand.LEAVE,
                                                                 remove_ids=[int(i) for i in ids])))

    def _take_truth(self, t_ns: int) -> SwarmGroundTruth | None:
        while (data := take_raw(self.truth_sub, SwarmGroundTruth)) is not None:
            if stamp_ns(data) == t_ns:
                return deserialize_message(data, SwarmGroundTruth)
        return None

    def _reject(self, reason: str) -> None:
        self.rejected[reason] = self.rejected.get(reason, 0) + 1

    def _on_truth(self, msg: SwarmGroundTruth) -> None:
        n = len(msg.robot_ids)
        if not all(len(a) == n for a in (msg.x, msg.y, msg.yaw, msg.vx, msg.vy)):
            self._reject("ground truth arrays differ in length")
            return
        self.bodies.update(int(rid) for rid in msg.robot_ids)
        keep = [k for k, rid in enumerate(msg.robot_ids) if rid not in self.exclude]
        xy = np.column_stack([np.asarray(msg.x)[keep], np.asarray(msg.y)[keep]]) if keep else np.zeros((0, 2))
        vxy = np.column_stack([np.asarray(msg.vx)[keep], np.asarray(msg.vy)[keep]]) if keep else np.zeros((0, 2))
        ok = np.all(np.isfinite(xy), axis=1) & np.all(np.isfinite(vxy), axis=1)
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        pos = {int(msg.robot_ids[k]): (msg.x[k], msg.y[k]) for k in keep}
        self.m.remember_positions(t, pos)
        self.m.final_positions = pos
        self.m.trace(t, pos)
        s = self.m.add(t, xy[ok], vxy[ok], self.formed_delta)
        if s is not None and self.m.pattern is not None:
            yaw = np.asarray(msg.yaw)[keep][ok] if keep else np.zeros(0)
            ids = [int(msg.robot_ids[k]) for k, good in zip(keep, ok) if good]
            meter = self.m.pattern
            self.m.pattern.add(t, xy[ok], yaw, {r: meter.opinion(*self.m.opinions[r]) for r in ids
                                                if r in self.m.opinions}, ids)
        if s is not None:
            self.delta_pub.publish(Float64(data=float(s.delta)))
            self.v_pub.publish(Float64(data=float(s.v_norm)))
            if self.on_sample is not None:
                return self.on_sample(s)
        return None

    def _authentic(self, msg) -> bool:
        """With the swarm key: the message verifies and is fresh (a refused one is counted; a RobotState no
        newer than the last one taken from its sender is a duplicate, dropped uncounted)."""
        reason = auth_reject_reason(self.swarm_key, self.freshness, msg, self.now)
        if reason:
            self._reject(reason)
        return reason is None

    def _on_deposit(self, msg: PheromoneDeposit) -> None:
        if not self._authentic(msg):
            return
        if reason := deposit_reject_reason(msg, self.n_places, self.limits):
            self._reject(reason)
            return
        self.m.evaporate_to(stamp_seconds(msg))  # the deposit's own time
        self.m.pheromone.merge(deposit_from_msg(msg))  # once per deposit_id; invalid ones are counted, not used

    def _on_status(self, msg: WorldStatus) -> None:
        if not (math.isfinite(msg.sim_time) and 0.0 <= msg.sim_time < 1e9 and len(msg.links_a) == len(msg.links_b)):
            self._reject("implausible world status")
            return
        if not self.lockstep:  # lockstep: deposits evaporate on their own stamps only (a fixed order)
            self.m.evaporate_to(msg.sim_time)
            self.now = max(self.now, msg.sim_time)
        self.m.sim_time, self.m.rtf = msg.sim_time, msg.real_time_factor
        self.m.robots_active, self.m.links = msg.robots_active, len(msg.links_a)
        self.m.link_pairs = sorted((min(a, b), max(a, b)) for a, b in zip(msg.links_a, msg.links_b))
        self.m.ever_linked.update(self.m.link_pairs)

    def _on_pose(self, msg: RobotState) -> None:
        if msg.robot_id in self.exclude or msg.robot_id not in self.bodies:
            return  # a dead robot, or an id no robot has (a spoofed pose)
        if not self._authentic(msg):
            return
        if reason := state_reject_reason(msg, self.limits):
            self._reject(reason)
            return
        self.m.heard_from(msg.robot_id, msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
        self.m.layers[msg.robot_id] = msg.layer
        self.m.pose_links[msg.robot_id] = tuple(int(i) for i in msg.links)
        if msg.on_target:
            self.m.ever_on_target.add(msg.robot_id)
            if self.m.first_on_target is None:  # dated by the state's stamp, not by when it arrived
                self.m.first_on_target = stamp_seconds(msg)
        if msg.target_known:
            self.m.opinions[msg.robot_id] = (msg.target_x, msg.target_y)
            t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            # by itself: its own ground sensor found the area (now or earlier, e.g. a finder whose
            # probe ends just off the disc)
            self.m.learned(msg.robot_id, t, msg.robot_id in self.m.ever_on_target, self.comm_range)
