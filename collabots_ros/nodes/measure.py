"""The experiment's measurement node, the rclpy shell of metrics/measurement.py (ARGoS' loop functions): it
listens to /world/ground_truth (which no robot reads), /world/status and the layers robots publish
on /swarm/pose, and keeps a time series. Nothing it computes is ever sent to a robot.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable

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
from collabots_ros.metrics.measurement import Measurement, Sample, Topology
from collabots_ros.trust.neighbourhood import Limits
from collabots_ros.lockstep import OBSERVER, Inbox
from collabots_ros.nodes.convert import deposit_from_msg
from collabots_ros.trust.signing import auth_reject_reason, lockstep_reject_reason, sign, stamp_seconds
from collabots_ros.trust.plausibility import deposit_reject_reason, state_reject_reason
from collabots_ros.nodes.guard import CallbackGuard
from collabots_ros.nodes.lockstep import COMMAND_QOS, COMMAND_TOPIC, STEP_QOS, STEP_TOPIC, SWARM_DEPTH, poll_until
from collabots_ros.nodes.polled import Polled, polled_subscription, take_raw
from collabots_ros.specs.robot import DEFAULTS as ROBOT
from collabots_ros.trust.swarm_key import Freshness, SwarmKey
from collabots_ros.wire import NS, stamp_ns

ORDERING_TOPIC = "/swarm/measure/ordering_factor"  # std_msgs/Float64: Δ
VELOCITY_TOPIC = "/swarm/measure/velocity"  # std_msgs/Float64: |V| / v_max


class MeasureNode(Node):
    def __init__(self, topology: Topology, formed_delta: float, exclude: set[int] | None = None,
                 comm_range: float = ROBOT["comm_range"], pheromone: PheromoneParams | None = None, n_places: int = 0,
                 limits: Limits | None = None, lockstep: bool = False, watch_steps: bool = False,
                 on_sample: Callable[[Sample], tuple[list[int], bool]] | None = None,
                 swarm_key: SwarmKey | None = None, key_window: float = 5.0, **node_kwargs):
        """n_places: the robots' topological map's size (deposits naming other places are rejected; 0: any);
        limits: what a plausible RobotState or deposit is, as the robots check it. on_sample: called with every
        ground-truth sample once it is taken (the launcher's loop functions); returns the robots that leave the
        run now and whether it ends. watch_steps (a robot host's launcher in a lockstep run, not the observer):
        it follows the world's announces and periods only (start_seen, step_period) and may send LEAVE, so that
        the launcher there restarts a process that holds the start-up and lets a dead one's robots leave.
        lockstep: this node is the world's observer (docs/lockstep.md): it takes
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
                          self._reject, running=self.context.ok).wrap
        self.m = Measurement(topology, pheromone=PheromoneTable(pheromone, owner="measure"))
        self.formed_delta = formed_delta
        self.exclude = exclude if exclude is not None else set()  # robots known dead (fault runs)
        self.bodies: set[int] = set()  # robot ids the world has bodies for: anything else is not a robot
        self.on_sample = on_sample
        self.lockstep = lockstep
        self.step_period = -1  # the last period the world announced (lockstep)
        # lockstep start-up in the announces: (HELLOs held, READYs held, robot ids, wall time those last changed)
        self.start_seen: tuple[frozenset, frozenset, tuple, float] | None = None
        self.sent: dict[str, int] = {}  # swarm messages published through the last period (the Step's counts)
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
            if watch_steps:
                self.answer = self.create_publisher(StepCommand, COMMAND_TOPIC, COMMAND_QOS)
                self.create_subscription(Step, STEP_TOPIC, g(self._on_step, "step"), STEP_QOS)
        self.watch_steps = watch_steps
        # Δ and |V|/v_max as topics, for Foxglove's plots and the bag (config/foxglove/swarm.json)
        self.delta_pub = self.create_publisher(Float64, ORDERING_TOPIC, 10)
        self.v_pub = self.create_publisher(Float64, VELOCITY_TOPIC, 10)

    # --- lockstep: the world's observer ------------------------------------------------------------
    def _seen(self, m: Step) -> None:
        """An announce's HELLO and READY sets, and since when they have not changed (the start-up watch)."""
        seen = (frozenset(m.hello_ids), frozenset(m.ready_ids))
        if self.start_seen is None or seen != self.start_seen[:2]:
            self.start_seen = (*seen, tuple(m.robot_ids), time.monotonic())

    def _on_step(self, m: Step) -> None:
        if reason := lockstep_reject_reason(self.swarm_key, m):  # not the world's
            self._reject(reason)
            return
        if m.announce:
            self._seen(m)
            if (self.lockstep and OBSERVER not in m.ready_ids and self.truth_sub.get_publisher_count() >= 1
                    and all(sub.get_publisher_count() >= len(m.robot_ids) for sub in self.swarm_subs)):
                self.answer.publish(sign(self.swarm_key, StepCommand(robot_id=OBSERVER, period=m.period,
                                                                     phase=StepCommand.READY)))
            return
        self.step_period = max(self.step_period, int(m.period))  # the launcher kills a leaver once it is past
        if not self.lockstep or m.stop or not m.observe or m.period < self.next_period:  # watch_steps: no more
            return
        # at the sample's period, not the last Step heard: the run's end is a sample, so every repeat has these
        self.sent = {"states": sum(m.states_sent), "chirps": sum(m.chirps_sent), "deposits": sum(m.deposits_sent)}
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
        longer. Before the first period the world forgets their HELLO instead (a restarted process says it
        again). Without lockstep nothing waits for them anyway."""
        if (self.lockstep or self.watch_steps) and ids:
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
