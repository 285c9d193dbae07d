"""The robot node: one robot's brain. It sees its own sensors and odometry and what neighbours within
comm_range told it, runs the subsumption controller, and drives its body through cmd_vel.

    ros2 run collabots_ros robot --ros-args -p robot_id:=3 -r __ns:=/robot_3 --params-file config/robot.yaml

The swarm topics are heard through a neighbour filter on the sender position (collabots_ros.nodes.filtered:
shared by the robot nodes of one process, or DDS content filters with content_filter true); every message
is then checked for exact distance and validity, and counted.
"""
from __future__ import annotations

import math
import sys

import numpy as np
import rclpy
import rclpy.executors
from collabots_msgs.msg import Chirp, PheromoneDeposit, RobotState, RobotStatus, SensorFrame, StepCommand
from collabots_msgs.srv import Link
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from sensor_msgs.msg import Illuminance, LaserScan, Range
from std_msgs.msg import Bool

from collabots_ros.behaviour.chirp import Arena
from collabots_ros.behaviour.controller import Controller
from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.behaviour.perception import ChirpHeard, Neighbour
from collabots_ros.behaviour.plugin import (
    Guarded,
    Pheromone,
    PluginError,
    Robot,
    load_plugin,
    params_from,
    plugin_name,
    specs_of,
)
from collabots_ros.core.pheromone import PheromoneParams, PheromoneTable
from collabots_ros.core.topomap import TopologicalMap
from collabots_ros.neighbourhood import (
    FilterBox,
    Limits,
    Neighbourhood,
    SeenChirps,
    drop_stale,
)
from collabots_ros.node_params import (
    ParameterError,
    dataclass_from,
    declare_all,
    swarm_key_param,
)
from collabots_ros.nodes import convert
from collabots_ros.nodes.filtered import FanOut, MovingFilter, Topic
from collabots_ros.nodes.guard import CallbackGuard
from collabots_ros.nodes.lockstep import FRAME_QOS, FrameReader, LockstepDriver
from collabots_ros.nodes.polled import Latest, Polled, polled_subscription
from collabots_ros.nodes.shutdown import quiet_main, ros_init, stopping
from collabots_ros.specs.robot import BEHAVIOUR_NAMES, BEHAVIOUR_PARAMS, ROBOT_PARAMS
from collabots_ros.swarm_key import KEYED_PARAMS_REFUSED, Freshness

SWARM_POSE, SWARM_CHIRP, SWARM_PHEROMONE = "/swarm/pose", "/swarm/chirp", "/swarm/pheromone"
WALL_PERIOD = 0.5  # wall s between the steady-clock ticks (watchdog; sensors while sim time is 0)
STALL_SIM_S = 2.0  # sim s without a control tick that mean dead timers (at least 20 control periods)
# pose is a stream (latest wins); chirps and deposits are events, delivered reliably
POSE_QOS = QoSProfile(depth=20, reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
EVENT_QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
# lockstep: every RobotState counts (a receiver waits for all of them), so the pose stream is reliable too
LOCKSTEP_POSE_QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE,
                               durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)


class RobotNode(Node):
    def __init__(self, fanout: FanOut | None = None, driver: LockstepDriver | None = None, **node_kwargs) -> None:
        """fanout: the swarm subscriptions shared by the robot nodes of this process (collabots_ros.nodes.
        filtered; None: this node's own). Content-filtered subscriptions (content_filter true) are per node.
        driver: lockstep, the process's LockstepDriver (None: this node's own)."""
        super().__init__("robot", parameter_overrides=[Parameter("use_sim_time", value=True)], **node_kwargs)
        p = declare_all(self, ROBOT_PARAMS + BEHAVIOUR_PARAMS)
        try:  # the controller plug-in, and its own parameters from its spec
            self.plugin_cls = load_plugin(p["controller"])
            p.update(declare_all(self, specs_of(self.plugin_cls)))
            plugin_params = params_from(self.plugin_cls, p)
        except PluginError as e:
            raise ParameterError(str(e)) from None
        self.values = p
        self.robot_id = int(p["robot_id"])
        self.lockstep = bool(p["lockstep"])
        if self.lockstep and (bool(p["content_filter"]) or not bool(p["poll_inputs"])):
            raise ParameterError("lockstep needs content_filter false and poll_inputs true (docs/lockstep.md)")
        self.lock_t: float | None = None  # lockstep: sim time of the period being computed
        self.sent = [0, 0, 0]  # RobotStates, Chirps, PheromoneDeposits published (lockstep's running totals)
        if self.lockstep:  # no /clock: the period's time comes with the world's Step
            self.set_parameters([Parameter("use_sim_time", value=False)])
        self.behaviour = dataclass_from(BehaviourParams, p)
        self.limits = Limits(max_robot_id=int(p["max_robot_id"]), position_limit=float(p["position_limit"]))
        self.use_filter = bool(p["content_filter"])
        # the swarm key (collabots_ros/swarm_key.py): read from its file, never logged nor a parameter value
        self.swarm_key = swarm_key_param(p["swarm_key_file"])
        self.freshness = Freshness(float(p["swarm_key_window"]))
        self.box = FilterBox(float(p["comm_range"]), float(p["filter_margin"]))
        self.hood = Neighbourhood(self.robot_id, float(p["comm_range"]))
        # every callback below runs guarded: an exception drops its input, counts as a rejection, the robot goes on
        self.guard = CallbackGuard(self._log_error, self.hood.reject)
        g = self.guard.wrap
        # the discrete topological map, this robot's own pheromone table and its way to the target
        self.topomap = TopologicalMap.grid(0.0, 0.0, float(p["arena_width"]), float(p["arena_height"]),
                                           float(p["map_spacing"]))
        self.pheromone = PheromoneTable(dataclass_from(PheromoneParams, p), owner=str(self.robot_id))
        rng = np.random.default_rng([int(p["seed"]), self.robot_id])
        # the arena this robot knows (its map's extent): meeting points outside it are rejected, its own
        # are kept inside it
        arena = Arena(0.0, 0.0, float(p["arena_width"]), float(p["arena_height"]))
        # the plug-in sees its Robot only (behaviour/plugin.py): link requests go to the world's /world/link
        # service, answers come back through robot.links; deposits it lays are sent from here
        self.robot = Robot(self.robot_id, plugin_params, self.behaviour, rng, Pheromone(self.pheromone, self.topomap),
                           arena=arena, config=dict(p), log=self.get_logger().info)
        try:
            self.plugin = self.plugin_cls(self.robot)
        except Exception as e:  # noqa: BLE001 - the user's constructor
            raise ParameterError(f"controller {plugin_name(self.plugin_cls)} on robot {self.robot_id}: construction "
                                 f"failed: {type(e).__name__}: {e}") from None
        self.guarded = Guarded(self.plugin, str(p["controller"]), self.robot_id, self.behaviour)
        # the paper's controller's parts, for its counters (None for another plug-in)
        self.controller: Controller | None = getattr(self.plugin, "controller", None)
        self.assembly = getattr(self.plugin, "assembly", None)
        self.stigmergy = getattr(self.plugin, "stigmergy", None)
        self.link_client = self.create_client(Link, "/world/link")
        self._link_pending: set[tuple[int, bool]] = set()
        expected_ns = f"/robot_{self.robot_id}"
        if self.get_namespace() != expected_ns:
            self.get_logger().warning(f"namespace is {self.get_namespace()!r}; the world drives robot "
                                      f"{self.robot_id} on {expected_ns}")

        # own sensors (published by the world node in this namespace)
        self.odom: Odometry | None = None
        self.scan: LaserScan | None = None
        self.light = 0.0
        self.on_target = False
        self.cliff = math.nan  # m of drop ahead (nan until the world's cliff sensor is heard)
        warn = bool(p["qos_event_warnings"])
        sub_events = None if warn else SubscriptionEventCallbacks(use_default_callbacks=False)
        pub_events = None if warn else PublisherEventCallbacks(use_default_callbacks=False)
        # with poll_inputs every sensor is read at the control tick (odometry first: it moves the filter box),
        # and while sim time stands at 0 by the wall-clock tick (a waiting world needs to hear "up")
        poll = bool(p["poll_inputs"])
        self.polled = Polled() if poll else None  # None: every sample wakes the executor
        self.sensors: list[Latest] = []
        # lockstep: one SensorFrame per period instead of the five sensor topics
        self.frames = (FrameReader(polled_subscription(self, self.polled, SensorFrame, "sensors", FRAME_QOS, sub_events))
                       if self.lockstep else None)
        for msg_type, topic, cb in (() if self.lockstep else (
                (Odometry, "odom", self._on_odom), (Range, "cliff", self._on_cliff),
                (LaserScan, "proximity", self._on_scan), (Illuminance, "light", self._on_light),
                (Bool, "ground", self._on_ground))):
            if self.polled is not None:
                sub = polled_subscription(self, self.polled, msg_type, topic, qos_profile_sensor_data, sub_events)
                self.sensors.append(Latest(sub, msg_type, g(cb), self.hood.reject))
            else:
                self.create_subscription(msg_type, topic, g(cb), qos_profile_sensor_data, event_callbacks=sub_events)

        def publisher(msg_type, topic: str, qos):
            return self.create_publisher(msg_type, topic, qos, event_callbacks=pub_events)
        self.cmd_pub = publisher(Twist, "cmd_vel", 10)
        self.status_pub = publisher(RobotStatus, "status", 10)
        self.pose_pub = publisher(RobotState, SWARM_POSE, LOCKSTEP_POSE_QOS if self.lockstep else POSE_QOS)
        self.chirp_pub = publisher(Chirp, SWARM_CHIRP, EVENT_QOS)
        self.deposit_pub = publisher(PheromoneDeposit, SWARM_PHEROMONE, EVENT_QOS)
        # the neighbour filter (collabots_ros.nodes.filtered): nothing is heard before the first odometry
        # gives the box its centre
        topics = [Topic(RobotState, SWARM_POSE, g(self._on_state), LOCKSTEP_POSE_QOS if self.lockstep else POSE_QOS),
                  Topic(Chirp, SWARM_CHIRP, g(self._on_chirp), EVENT_QOS),
                  Topic(PheromoneDeposit, SWARM_PHEROMONE, g(self._on_deposit), EVENT_QOS)]
        if self.use_filter:
            self.swarm = MovingFilter(self, topics, self.box, on_reject=self.hood.reject, on_outside=self.hood.outside,
                                      poll=poll, own_id=self.robot_id)
        else:
            self.swarm = (fanout or FanOut()).join(self, topics, self.box, on_reject=self.hood.reject,
                                                   on_outside=self.hood.outside, event_callbacks=sub_events,
                                                   poll=poll, own_id=self.robot_id)
        self.chirps_seen = SeenChirps()  # the overlap of the old and the new filter delivers twice

        self.neighbours: dict[int, Neighbour] = {}
        self.chirps: list[ChirpHeard] = []
        self.last_action = None
        # RobotState goes out from the control tick when it is not faster than the control (one timer less
        # for the executor to wake for); a faster state_rate gets its own timer
        self.control_period, self.state_period = 1.0 / float(p["control_rate"]), 1.0 / float(p["state_rate"])
        self.state_in_tick = self.state_period >= self.control_period - 1e-9
        self.state_due = 0.0  # sim time the next RobotState is due at (state_in_tick)
        self.periods = {self._control: self.control_period,
                        **({} if self.state_in_tick else {self._publish_state: self.state_period}),
                        self._publish_status: 1.0 / float(p["status_rate"]),
                        self.pheromone.evaporate: float(p["evaporation_period"])}
        self.timers_made = 0  # sets of timers created: 1, plus one per re-creation by the watchdog
        self.last_tick = math.nan  # sim time of the last control tick
        self.timers_made_at = math.nan  # sim time the timers were last made at
        self.stalled = 0  # wall ticks in a row that saw sim time run on without a control tick
        if self.lockstep:  # the world's Step is the only timer: the driver ticks this node
            self.due = {"status": 0.0, "evaporate": float(p["evaporation_period"])}
            self.driver = driver or LockstepDriver(self.control_period, float(p["lockstep_wait"]))
            self.driver.join(self, self.swarm.fanout)
        else:
            self._make_timers()
            # a wall-clock (steady) tick: the timer watchdog, and the sensors' reading while sim time stands at 0
            self.wall_timer = self.create_timer(WALL_PERIOD, g(self._wall_tick),
                                                clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.add_on_set_parameters_callback(
            g(self._on_set_parameters, default=SetParametersResult(successful=False, reason="internal error")))
        self.get_logger().info(f"robot {self.robot_id} up: comm_range {self.box.comm_range} m, "
                               f"content filter {'on' if self.use_filter else 'off'}, "
                               f"swarm key {'on' if self.swarm_key else 'off'}")

    def _log_error(self, text: str) -> None:
        if self.context.ok():  # a publish racing the shutdown is a stop, not an error
            self.get_logger().error(text)

    # --- parameters set at run time (read-only ones never get here: rclpy refuses them) ------------
    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        if self.swarm_key is not None:  # anyone on the domain can call the parameter services: not a key holder
            return SetParametersResult(successful=False, reason=KEYED_PARAMS_REFUSED)
        new = {q.name: q.value for q in params if q.name in self.values}
        v = {**self.values, **new}
        try:
            FilterBox(float(v["comm_range"]), float(v["filter_margin"]))  # validates
            limits = Limits(max_robot_id=int(v["max_robot_id"]), position_limit=float(v["position_limit"]))
            behaviour = dataclass_from(BehaviourParams, v) if BEHAVIOUR_NAMES & set(new) else None
            own = {s.name for s in specs_of(self.plugin_cls)}
            plugin_params = params_from(self.plugin_cls, v) if own & set(new) else None
        except ValueError as e:
            return SetParametersResult(successful=False, reason=str(e))
        if behaviour is not None or plugin_params is not None:
            self.plugin.retune(behaviour, plugin_params)
        if {"comm_range", "filter_margin"} & set(new):
            self.box.resize(float(v["comm_range"]), float(v["filter_margin"]))  # re-subscribes on the next odom
            self.hood.comm_range = float(v["comm_range"])
        self.limits = limits
        self.values = v
        if new:
            self.get_logger().info("set " + ", ".join(f"{k} {val}" for k, val in sorted(new.items())))
        return SetParametersResult(successful=True)

    # --- sensors -------------------------------------------------------------------------------
    def _on_odom(self, msg: Odometry) -> None:
        self.odom = msg
        x, y = convert.odom_xy(msg)
        if not (math.isfinite(x) and math.isfinite(y)):
            return
        first = not self.swarm.started
        self.swarm.update(x, y)  # centres the box on the first fix, moves it when the robot has moved
        if first and self.use_filter and not self.swarm.filter_enabled:
            self.get_logger().warning("content filter not enabled by the middleware; distance check only")
        if msg.header.stamp.sec == 0 and msg.header.stamp.nanosec == 0:
            # "up": tells a world holding its clock at 0 (wait_for_robots) that this robot is running;
            # repeated until the clock moves, as the world may not have matched us yet
            self.cmd_pub.publish(Twist())

    def _make_timers(self) -> None:
        for t in getattr(self, "_timers_own", []):
            self.destroy_timer(t)
        self._timers_own = [self.create_timer(period, self.guard.wrap(cb)) for cb, period in self.periods.items()]
        self.timers_made += 1
        self.timers_made_at = self._now()

    def _wall_tick(self) -> None:
        """Every WALL_PERIOD wall s. Sim-time timers created before /clock ran were seen, rarely (1 robot of
        12 in one demo run), never to fire while the executor went on serving everything else: the robot sat
        silent. Sim time run on by more than STALL_SIM_S with no control tick, seen at two wall ticks in a row
        (a starved process runs its due timers in the same executor pass as the clock), means the timers are
        dead, not late: make them anew."""
        now = self._now()
        if now <= 0.0:
            if self.sensors:
                self._take_sensors()  # odometry stamped 0: tells a world holding its clock that we are up
            return
        since = now - max(x for x in (self.last_tick, self.timers_made_at, 0.0) if not math.isnan(x))
        self.stalled = self.stalled + 1 if since > max(STALL_SIM_S, 20 * self.control_period) else 0
        if self.stalled >= 2 and self.timers_made < 10:
            self.get_logger().warning(f"no control tick since sim {self.last_tick:.1f} s while sim time ran on to "
                                      f"{now:.1f} s: making the timers anew")
            self.stalled = 0
            self._make_timers()

    def _on_scan(self, msg: LaserScan) -> None:
        self.scan = msg

    def _on_light(self, msg: Illuminance) -> None:
        self.light = convert.light_reading(msg)

    def _on_cliff(self, msg: Range) -> None:
        self.cliff = convert.cliff_reading(msg)

    def _on_ground(self, msg: Bool) -> None:
        self.on_target = bool(msg.data)

    # --- neighbours ----------------------------------------------------------------------------
    def _now(self) -> float:
        if self.lock_t is not None:
            return self.lock_t
        return self.get_clock().now().nanoseconds * 1e-9

    def _stamp(self):
        return convert.to_time(self.lock_t) if self.lock_t is not None else self.get_clock().now().to_msg()

    def _send(self, kind: int, msg) -> None:
        """Sign and publish a swarm message (0 RobotState, 1 Chirp, 2 PheromoneDeposit), counted for lockstep."""
        (self.pose_pub, self.chirp_pub, self.deposit_pub)[kind].publish(convert.sign(self.swarm_key, msg))
        self.sent[kind] += 1

    def _heard(self, sender: int, reason: str | None, x: float, y: float, now: float, state: bool = False) -> bool:
        """Counts the message: rejected (why), out of range, or delivered (True). Only a RobotState makes
        its sender heard: a chirp or deposit names a sender it may not be."""
        if reason:
            self.hood.reject(reason)
            return False
        return self.hood.in_range(sender, x, y, *convert.odom_xy(self.odom), now, hear=state)

    def _on_state(self, m: RobotState) -> None:
        if m.robot_id == self.robot_id:
            return
        now = self._now()
        if (auth := convert.auth_reject_reason(self.swarm_key, self.freshness, m, now)) == "":
            return  # the same RobotState through the old and the new filter
        if self._heard(m.robot_id, auth or convert.state_reject_reason(m, self.limits), m.x, m.y, now, state=True):
            self.neighbours[m.robot_id] = convert.neighbour_from_state(m, now, self.limits.max_robot_id)

    def _on_chirp(self, m: Chirp) -> None:
        if m.sender_id == self.robot_id:
            return
        now = self._now()
        reason = convert.auth_reject_reason(self.swarm_key, self.freshness, m, now) or convert.chirp_reject_reason(m, self.limits)
        if (self._heard(m.sender_id, reason, m.x, m.y, now)
                and self.chirps_seen.first(convert.chirp_key(m), now)):
            self.chirps.append(convert.chirp_heard(m, now))

    def _on_deposit(self, m: PheromoneDeposit) -> None:
        if m.sender_id == self.robot_id:
            return
        now = self._now()
        reason = (convert.auth_reject_reason(self.swarm_key, self.freshness, m, now)
                  or convert.deposit_reject_reason(m, self.topomap.n_places, self.limits))
        if self._heard(m.sender_id, reason, m.x, m.y, now):
            dep = convert.deposit_from_msg(m)
            if self.pheromone.merge(dep) and self.odom is not None:  # exactly once per deposit_id; counted
                relay = self.plugin.heard_deposit(dep, list(m.path), int(m.relay_hops))
                if relay is not None:  # passed on with the hop count, to the own neighbours only
                    out = convert.deposit_msg(self.robot_id, *convert.odom_xy(self.odom), relay, list(m.path),
                                              self._stamp(), relay_hops=int(m.relay_hops) + 1)
                    self._send(2, out)

    # --- control -------------------------------------------------------------------------------
    def _take_sensors(self) -> None:
        for sensor in self.sensors:
            sensor.poll()

    def _take_inputs(self) -> None:
        """poll_inputs: what arrived since the last tick, through the same callbacks as when it wakes us."""
        if self.polled is not None:
            self._take_sensors()  # odometry first: it moves the box the swarm messages are screened on
            if self.swarm.started:
                self.swarm.poll()

    def _control(self) -> None:
        """Free-running: the sim-time control timer."""
        self._take_inputs()
        action = self._decide(self._now())
        if action is None:
            return
        self.cmd_pub.publish(convert.twist(action.v, action.omega))
        for other, attach, hinge in self.robot.links.take():
            self._request_link(other, attach, hinge)

    # --- lockstep (collabots_ros/nodes/lockstep.py drives these) --------------------------------
    def lockstep_frame(self, f: SensorFrame | None, t: float) -> None:
        """The period's sensors (None: the frame did not come; the last readings stand)."""
        self.lock_t = t
        if f is None:
            return
        stamp = convert.to_time(t)
        self.odom = convert.odometry(self.robot_id, stamp, f.x, f.y, f.yaw, f.vx, f.vy, f.omega)
        if f.fresh & SensorFrame.PROXIMITY:
            self.scan = convert.frame_scan(f)
        if f.fresh & SensorFrame.LIGHT:
            self.light = f.light if math.isfinite(f.light) else 0.0
        if f.fresh & SensorFrame.GROUND:
            self.on_target = bool(f.ground)
            self.cliff = float(f.cliff) if math.isfinite(f.cliff) and f.cliff >= 0.0 else math.nan
        x, y = f.x, f.y
        if math.isfinite(x) and math.isfinite(y):
            self.swarm.update(x, y)
        for other, attach, ok in zip(f.link_other, f.link_attach, f.link_ok):
            self.robot.links.result(int(other), bool(attach), bool(ok))
            self.get_logger().info(f"link {'attach' if attach else 'detach'} {self.robot_id}-{other}: "
                                   f"{'ok' if ok else f.link_message or 'refused'}")

    def lockstep_tick(self, k: int, t: float) -> StepCommand:
        """Period k: decide, say what neighbours must hear, and answer the world."""
        self.lock_t = t
        action = self._decide(t)
        cmd = StepCommand(robot_id=self.robot_id, period=k, phase=StepCommand.COMMAND)
        if action is not None:
            cmd.v, cmd.omega = float(action.v), float(action.omega)
            reqs = self.robot.links.take()[:16]
            if reqs:
                cmd.link_other = [o for o, _, _ in reqs]
                cmd.link_attach = [a for _, a, _ in reqs]
                cmd.link_hinge = [h for _, _, h in reqs]
        if t + 1e-9 >= self.due["evaporate"]:
            self.due["evaporate"] += self.periods[self.pheromone.evaporate]
            self.pheromone.evaporate()
        if t + 1e-9 >= self.due["status"]:
            self.due["status"] += self.periods[self._publish_status]
            self._publish_status()
        cmd.states_sent, cmd.chirps_sent, cmd.deposits_sent = self.sent
        return cmd

    def _decide(self, now: float):
        """One control period at sim time `now`, inputs taken: the controller's Action (None before the
        first odometry), with the deposits, chirps and RobotState it makes published."""
        self.last_tick = now
        if self.odom is None:
            return None
        drop_stale(self.neighbours, now, 4 * self.behaviour.neighbour_ttl)
        chirps, self.chirps = self.chirps, []
        action, failed = self.guarded.step(convert.perception(now, self.odom, self.scan, self.light, self.on_target,
                                                              self.cliff, dict(self.neighbours), chirps))
        log = self.get_logger()
        if failed:  # one line; the robot stands still from now on, the launcher reports it (swarm.py)
            log.error(failed)
            self.robot.links.take()
        self.last_action = action
        for reason in self.robot.rejected:
            self.hood.reject(reason)  # inputs the plug-in refused (implausible chirps) count with the node's own
        self.robot.rejected.clear()
        x, y = convert.odom_xy(self.odom)
        stamp = self._stamp()
        for path, deposit in self.robot.pheromone.take():
            self._send(2, convert.deposit_msg(self.robot_id, x, y, deposit, path, stamp))
            log.info(f"deposited pheromone on a {len(path) - 1}-hop trail"
                     + (" to the target" if self.controller is not None else ""))
        for c in action.chirps:
            self._send(1, convert.chirp_msg(self.robot_id, x, y, c, stamp))
        if (self.state_in_tick or self.lockstep) and now + 1e-9 >= self.state_due:
            # the next due time advances by whole periods from the last (no drift, no burst after a stall)
            self.state_due = max(self.state_due + self.state_period, now + self.state_period - self.control_period / 2)
            self._publish_state()
        return action

    def _request_link(self, other: int, attach: bool, hinge: bool) -> None:
        """Ask the world for a physical link (or its release); the answer goes back to layer 5."""
        key = (other, attach)
        if key in self._link_pending or not self.link_client.service_is_ready():
            return  # asked already, or the world's service is not matched yet: layer 5 asks again
        self._link_pending.add(key)

        def done(fut) -> None:
            self._link_pending.discard(key)
            res = fut.result() if fut.exception() is None else None
            ok = bool(res is not None and res.success)
            self.robot.links.result(other, attach, ok)
            self.get_logger().info(f"link {'attach' if attach else 'detach'} {self.robot_id}-{other}: "
                                   f"{'ok' if ok else (res.message if res is not None else fut.exception())}")

        # a ramp call's chain is hinged (it bends over the foot and the crest), a gap's is rigid (a beam)
        req = convert.sign_link(self.swarm_key, Link.Request(robot_a=self.robot_id, robot_b=other, attach=attach,
                                                             hinge=hinge, stamp=self._stamp()))
        self.link_client.call_async(req).add_done_callback(self.guard.wrap(done))

    def _publish_state(self) -> None:
        if self.odom is not None:
            self._send(0, convert.robot_state(self.robot_id, self.odom, self.light, self.last_action, self.on_target))

    def _publish_status(self) -> None:
        self.status_pub.publish(convert.robot_status(self.robot_id, self.hood, self.box.updates, self._now(),
                                                     self._stamp()))

    def summary(self) -> str:
        h = self.hood
        reasons = ", ".join(f"{k}: {v}" for k, v in sorted(h.reject_reasons.items())) or "none"
        return (f"robot {self.robot_id}: delivered {h.delivered}, out of range {h.out_of_range}, "
                f"callback errors {self.guard.total}, "
                f"rejected {h.rejected} ({reasons}), "
                + (f"chirps held back unbacked {self.controller.relay.unbacked}, " if self.controller else "")
                + (f"controller failed ({self.guarded.error}), " if self.guarded.error else "")
                + f"filter updates {self.box.updates}, timers made anew {max(self.timers_made - 1, 0)}, "
                + (f"lockstep periods short of inputs {self.driver.gaps}, " if self.lockstep else "")
                + f"heard {sorted(h.heard)}; pheromone: {len(self.pheromone.as_dict())} edges, merged "
                f"{self.pheromone.merged}, duplicates {self.pheromone.duplicates}, rejected {self.pheromone.rejected}")


def split_group_args(argv: list[str]) -> tuple[list[int] | None, list[str]]:
    """`robot --ids 3,4,5 --ros-args ...`: several robot nodes in one process (one DDS participant).

    Each node gets its own robot_id and namespace; every other ROS argument applies to all of them.
    """
    if "--ids" not in argv:
        return None, argv
    k = argv.index("--ids")
    if k + 1 >= len(argv):
        raise ParameterError("--ids needs a comma-separated list of robot ids")
    try:
        ids = [int(v) for v in argv[k + 1].split(",") if v != ""]
    except ValueError:
        raise ParameterError(f"--ids: not a list of integers: {argv[k + 1]!r}") from None
    if not ids or len(set(ids)) != len(ids) or min(ids) < 0:
        raise ParameterError(f"--ids: need distinct non-negative ids (got {argv[k + 1]!r})")
    return ids, argv[:k] + argv[k + 2:]


def main(args: list[str] | None = None) -> int:
    return quiet_main(_run, args)


def _run(args: list[str] | None) -> int:
    argv = list(sys.argv if args is None else args)
    nodes: list[RobotNode] = []
    try:
        ids, argv = split_group_args(argv)
        if (err := ros_init("robot", args=argv)) is not None:
            print(err, file=sys.stderr)
            return 2
        executor = rclpy.executors.SingleThreadedExecutor()
        if ids is None:
            nodes.append(RobotNode())
        else:
            own = argv[argv.index("--ros-args") + 1:] if "--ros-args" in argv else []
            fanout = FanOut()  # one set of swarm subscriptions for the whole group
            driver = None  # lockstep: one driver for the group, made by the first node
            for i in ids:
                cli = ["--ros-args", *own, "-p", f"robot_id:={i}", "-r", f"__ns:=/robot_{i}"]
                nodes.append(RobotNode(fanout=fanout, driver=driver, cli_args=cli, use_global_arguments=False))
                driver = nodes[-1].driver if nodes[-1].lockstep else None
        for n in nodes:
            executor.add_node(n)
        executor.spin()
    except ParameterError as e:
        print(f"robot: invalid parameter: {e}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise
        # a publish raced the signal handler's shutdown ("publisher's context is invalid"): a stop
    finally:
        _close(nodes)
    return 0


def _close(nodes: list[RobotNode]) -> None:
    """Summaries, a stopped body, and shutdown, without a traceback whatever signal arrives meanwhile."""
    stopping()
    for node in nodes:
        try:
            if node.lockstep:  # a robot that stops leaves the run: the world waits for it no longer
                node.driver.send(StepCommand(robot_id=node.robot_id, phase=StepCommand.LEAVE))
        except Exception:  # noqa: BLE001, S110 - the context may already be gone at shutdown
            pass
        try:
            print(node.summary(), file=sys.stderr, flush=True)
            node.cmd_pub.publish(Twist())  # leave the body stopped
        except Exception:  # noqa: BLE001, S110 - the context may already be gone at shutdown
            pass
        try:
            node.destroy_node()
        except Exception:  # noqa: BLE001, S110
            pass
    rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
