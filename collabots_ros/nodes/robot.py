"""The robot node: one robot's brain. It sees its own sensors and odometry and what neighbours within
comm_range told it, runs the subsumption controller, and drives its body through cmd_vel.

    ros2 run collabots_ros robot --ros-args -p robot_id:=3 -r __ns:=/robot_3 --params-file config/robot.yaml

Subscriptions to the swarm topics carry a DDS content filter on the sender position (collabots_ros.
neighbourhood); every message is then checked for exact distance and validity, and counted.
"""
from __future__ import annotations

import math
import sys
from dataclasses import fields

import numpy as np
import rclpy
import rclpy.executors
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from collabots_msgs.msg import Chirp, PheromoneDeposit, RobotState, RobotStatus
from collabots_msgs.srv import Link
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Illuminance, LaserScan, Range
from std_msgs.msg import Bool

from collabots_ros.behaviour.assembly import SelfAssembly
from collabots_ros.behaviour.controller import Controller
from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.behaviour.perimeter import ProbePhase
from collabots_ros.behaviour.perception import ChirpHeard, Neighbour, Perception
from collabots_ros.core.pheromone import Deposit, PheromoneParams, PheromoneTable
from collabots_ros.core.topomap import TopologicalMap
from collabots_ros.neighbourhood import (FilterBox, Limits, Neighbourhood,
                                         check_chirp, check_deposit, check_state)
from collabots_ros.nodes.filtered import MovingFilter, Topic
from collabots_ros.node_params import ParameterError, ParamSpec, dataclass_specs, declare_all

SWARM_POSE, SWARM_CHIRP, SWARM_PHEROMONE = "/swarm/pose", "/swarm/chirp", "/swarm/pheromone"
# pose is a stream (latest wins); chirps and deposits are events, delivered reliably
POSE_QOS = QoSProfile(depth=20, reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
EVENT_QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)

ROBOT_PARAMS: list[ParamSpec] = [
    ParamSpec("robot_id", 0, 0, 1023, "this robot's id; its namespace is /robot_<id>"),
    ParamSpec("seed", 0, 0, 2**31 - 1, "seed of this robot's randomness (combined with robot_id)"),
    ParamSpec("comm_range", 1.5, 0.05, 100.0, "m; the robot hears only senders within this distance"),
    ParamSpec("filter_margin", 0.5, 0.01, 100.0,
              "m; the content-filter box is comm_range + margin and re-set after moving this far"),
    ParamSpec("content_filter", True, None, None,
              "use DDS content filters on sender position (false: receiver-side distance check only)"),
    ParamSpec("assembly", True, None, None,
              "run layer 5, self-assembly on terrain too hard alone (docs/assembly.md; false: no layer 5)"),
    ParamSpec("control_rate", 10.0, 0.5, 100.0, "Hz; controller ticks (sim time)"),
    ParamSpec("state_rate", 5.0, 0.1, 100.0, "Hz; RobotState on /swarm/pose"),
    ParamSpec("status_rate", 1.0, 0.1, 10.0, "Hz; RobotStatus counters on <ns>/status"),
    ParamSpec("max_robot_id", 1023, 0, 100000, "ids above this are rejected as unknown"),
    ParamSpec("position_limit", 1000.0, 1.0, 1e6, "m; positions beyond this are rejected as absurd"),
    ParamSpec("arena_width", 8.0, 0.5, 1000.0, "m; extent of the robot's topological map (x from 0)"),
    ParamSpec("arena_height", 8.0, 0.5, 1000.0, "m; extent of the robot's topological map (y from 0)"),
    ParamSpec("map_spacing", 0.5, 0.05, 100.0, "m; spacing of the places of the topological map"),
    ParamSpec("evaporation_period", 1.0, 0.05, 3600.0,
              "s (own clock); one pheromone evaporation iteration tau <- tau (1 - rho)"),
]

# every behaviour parameter is a node parameter of the same name (defaults: BehaviourParams)
BEHAVIOUR_PARAMS: list[ParamSpec] = dataclass_specs(BehaviourParams, note="behaviour (docs/behaviour.md)")


def quat_to_yaw(q) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


class RobotNode(Node):
    def __init__(self, **node_kwargs) -> None:
        super().__init__("robot", parameter_overrides=[Parameter("use_sim_time", value=True)], **node_kwargs)
        p = declare_all(self, ROBOT_PARAMS + BEHAVIOUR_PARAMS)
        self.robot_id = int(p["robot_id"])
        bp = {f.name: p[f.name] for f in fields(BehaviourParams)}
        if bp["perimeter_radius"] is not None and bp["perimeter_radius"] < 0:
            bp["perimeter_radius"] = None
        try:
            self.behaviour = BehaviourParams(**bp).validate()
        except ValueError as e:
            raise ParameterError(str(e)) from None
        self.limits = Limits(max_robot_id=int(p["max_robot_id"]), position_limit=float(p["position_limit"]))
        self.use_filter = bool(p["content_filter"])
        self.box = FilterBox(float(p["comm_range"]), float(p["filter_margin"]))
        self.hood = Neighbourhood(self.robot_id, float(p["comm_range"]))
        # the discrete topological map and this robot's own pheromone table (collabots_ros.core)
        self.topomap = TopologicalMap.grid(0.0, 0.0, float(p["arena_width"]), float(p["arena_height"]),
                                           float(p["map_spacing"]))
        self.pheromone = PheromoneTable(PheromoneParams(evaporation_period=float(p["evaporation_period"])),
                                        owner=str(self.robot_id))
        self.trail: list[int] = []  # places visited since the start, loop-erased
        self.deposited = False
        rng = np.random.default_rng([int(p["seed"]), self.robot_id])
        # layer 5: its link requests go to the world's /world/link service, answers come back to it
        self.assembly = SelfAssembly(self.robot_id) if bool(p["assembly"]) else None
        self.controller = Controller(self.robot_id, self.behaviour, rng, assembly=self.assembly)
        self.link_client = self.create_client(Link, "/world/link")
        self._link_pending: set[tuple[int, bool]] = set()
        expected_ns = f"/robot_{self.robot_id}"
        if self.get_namespace() != expected_ns:
            self.get_logger().warn(f"namespace is {self.get_namespace()!r}; the world drives robot "
                                   f"{self.robot_id} on {expected_ns}")

        # own sensors (published by the world node in this namespace)
        self.odom: Odometry | None = None
        self.scan: LaserScan | None = None
        self.light = 0.0
        self.on_target = False
        self.cliff = math.nan  # m of drop ahead (nan until the world's cliff sensor is heard)
        self.create_subscription(Odometry, "odom", self._on_odom, qos_profile_sensor_data)
        self.create_subscription(Range, "cliff", self._on_cliff, qos_profile_sensor_data)
        self.create_subscription(LaserScan, "proximity", self._on_scan, qos_profile_sensor_data)
        self.create_subscription(Illuminance, "light", self._on_light, qos_profile_sensor_data)
        self.create_subscription(Bool, "ground", self._on_ground, qos_profile_sensor_data)

        self.cmd_pub = self.create_publisher(Twist, "cmd_vel", 10)
        self.status_pub = self.create_publisher(RobotStatus, "status", 10)
        self.pose_pub = self.create_publisher(RobotState, SWARM_POSE, POSE_QOS)
        self.chirp_pub = self.create_publisher(Chirp, SWARM_CHIRP, EVENT_QOS)
        self.deposit_pub = self.create_publisher(PheromoneDeposit, SWARM_PHEROMONE, EVENT_QOS)
        # created once the first odometry gives the filter its centre (collabots_ros.nodes.filtered)
        self.swarm = MovingFilter(self, [Topic(RobotState, SWARM_POSE, self._on_state, POSE_QOS),
                                         Topic(Chirp, SWARM_CHIRP, self._on_chirp, EVENT_QOS),
                                         Topic(PheromoneDeposit, SWARM_PHEROMONE, self._on_deposit, EVENT_QOS)],
                                  self.box, self.use_filter, on_reject=self.hood.reject)
        self._chirps_seen: dict[tuple[int, int, int, int], float] = {}  # overlap of old and new filter

        self.neighbours: dict[int, Neighbour] = {}
        self.chirps: list[ChirpHeard] = []
        self.last_action = None
        self.create_timer(1.0 / float(p["control_rate"]), self._control)
        self.create_timer(1.0 / float(p["state_rate"]), self._publish_state)
        self.create_timer(1.0 / float(p["status_rate"]), self._publish_status)
        self.create_timer(float(p["evaporation_period"]), lambda: self.pheromone.evaporate())
        self.get_logger().info(f"robot {self.robot_id} up: comm_range {self.box.comm_range} m, "
                               f"content filter {'on' if self.use_filter else 'off'}")

    # --- sensors -------------------------------------------------------------------------------
    def _on_odom(self, msg: Odometry) -> None:
        self.odom = msg
        x, y = msg.pose.pose.position.x, msg.pose.pose.position.y
        if not (math.isfinite(x) and math.isfinite(y)):
            return
        first = not self.swarm.started
        self.swarm.update(x, y)  # subscribes on the first fix, re-subscribes when the box must move
        if first and self.use_filter and not self.swarm.filter_enabled:
            self.get_logger().warn("content filter not enabled by the middleware; distance check only")
        if msg.header.stamp.sec == 0 and msg.header.stamp.nanosec == 0:
            # "up": tells a world holding its clock at 0 (wait_for_robots) that this robot is running;
            # repeated until the clock moves, as the world may not have matched us yet
            self.cmd_pub.publish(Twist())

    def _on_scan(self, msg: LaserScan) -> None:
        self.scan = msg

    def _on_light(self, msg: Illuminance) -> None:
        self.light = msg.illuminance if math.isfinite(msg.illuminance) else 0.0

    def _on_cliff(self, msg: Range) -> None:
        self.cliff = float(msg.range) if math.isfinite(msg.range) and msg.range >= 0.0 else math.nan

    def _on_ground(self, msg: Bool) -> None:
        self.on_target = bool(msg.data)

    # --- neighbours ----------------------------------------------------------------------------
    def _own_xy(self) -> tuple[float, float]:
        pos = self.odom.pose.pose.position
        return pos.x, pos.y

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_state(self, m: RobotState) -> None:
        if m.robot_id == self.robot_id:
            return
        why = check_state(m.robot_id, m.x, m.y, m.velocity.linear.x, m.velocity.linear.y,
                          m.velocity.angular.z, m.fitness, m.best_x, m.best_y, m.best_fitness, self.limits)
        if why:
            self.hood.reject(why)
            return
        if not self.hood.in_range(m.robot_id, m.x, m.y, *self._own_xy(), self._now()):
            return
        target_ok = m.target_known and math.isfinite(m.target_x) and math.isfinite(m.target_y)
        self.neighbours[m.robot_id] = Neighbour(
            robot_id=m.robot_id, x=m.x, y=m.y, vx=m.velocity.linear.x, vy=m.velocity.linear.y,
            layer=m.layer, stamp=self._now(), fitness=m.best_fitness, best_x=m.best_x, best_y=m.best_y,
            on_target=m.on_target, perimeter_angle=m.perimeter_angle if math.isfinite(m.perimeter_angle)
            else math.nan, target_x=m.target_x if target_ok else math.nan,
            target_y=m.target_y if target_ok else math.nan,
            # links name robots by id: anything else is dropped, not trusted
            links=tuple(int(i) for i in m.links[:16] if int(i) <= self.limits.max_robot_id and int(i) != m.robot_id),
            heading_vote=m.heading_vote if math.isfinite(m.heading_vote) else math.nan)

    def _on_chirp(self, m: Chirp) -> None:
        if m.sender_id == self.robot_id:
            return
        why = check_chirp(m.sender_id, m.origin_id, m.x, m.y, m.target.x, m.target.y, m.target_radius,
                          m.strength, self.limits)
        if why:
            self.hood.reject(why)
            return
        if not self.hood.in_range(m.sender_id, m.x, m.y, *self._own_xy(), self._now()):
            return
        key, now = (m.sender_id, m.origin_id, m.seq, m.kind), self._now()
        if key in self._chirps_seen:
            return  # the same message through the retiring and the new subscription
        self._chirps_seen[key] = now
        if len(self._chirps_seen) > 512:
            self._chirps_seen = {k: t for k, t in self._chirps_seen.items() if now - t < 10.0}
        self.chirps.append(ChirpHeard(sender=m.sender_id, origin=m.origin_id, kind=m.kind, x=m.x, y=m.y,
                                      target_x=m.target.x, target_y=m.target.y,
                                      target_radius=m.target_radius, strength=m.strength, hops=m.hops,
                                      seq=m.seq, stamp=self._now()))

    def _on_deposit(self, m: PheromoneDeposit) -> None:
        if m.sender_id == self.robot_id:
            return
        why = check_deposit(m.sender_id, m.x, m.y, list(m.edge_from), list(m.edge_to), list(m.amounts),
                            n_places=self.topomap.n_places, lim=self.limits, deposit_id=m.deposit_id)
        if why:
            self.hood.reject(why)
            return
        if not self.hood.in_range(m.sender_id, m.x, m.y, *self._own_xy(), self._now()):
            return
        dep = Deposit(deposit_id=m.deposit_id, sender=str(m.sender_id),
                      edges=list(zip(m.edge_from, m.edge_to)), amounts=list(m.amounts), hops=float(m.hops))
        self.pheromone.merge(dep)  # exactly once per deposit_id; duplicates and rejects are counted

    def _update_trail(self, x: float, y: float, state: dict) -> None:
        """Remember the places travelled; on reaching the target, deposit on them and tell neighbours."""
        place = self.topomap.nearest_place(x, y)
        if place in self.trail:
            del self.trail[self.trail.index(place) + 1:]  # loop-erase: a path, not a wander
        else:
            self.trail.append(place)
        if self.deposited or not state.get("on_target") or len(self.trail) < 2:
            return
        self.deposited = True
        path = [self.trail[-1]]  # the longest run of linked places ending at the target
        for a in reversed(self.trail[:-1]):
            if path[0] not in self.topomap.neighbours(a) or len(path) >= self.limits.max_path_len:
                break
            path.insert(0, a)
        if len(path) < 2:
            return
        dep = self.pheromone.deposit(path, hops=len(path) - 1)  # aging: agefactor^hops
        msg = PheromoneDeposit(sender_id=self.robot_id, x=x, y=y, deposit_id=dep.deposit_id,
                               seq=int(dep.deposit_id.split(":")[1]), path=path,
                               edge_from=[a for a, _ in dep.edges], edge_to=[b for _, b in dep.edges],
                               amounts=[float(a) for a in dep.amounts], hops=min(len(path) - 1, 65535))
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = "world"
        self.deposit_pub.publish(msg)
        self.get_logger().info(f"deposited pheromone on a {len(path) - 1}-hop trail to the target")

    # --- control -------------------------------------------------------------------------------
    def _perception(self) -> Perception:
        o = self.odom
        pos, tw = o.pose.pose.position, o.twist.twist
        if self.scan is not None and self.scan.ranges:
            ranges = np.asarray(self.scan.ranges, dtype=float)
            angles = self.scan.angle_min + self.scan.angle_increment * np.arange(len(ranges))
            range_max = float(self.scan.range_max)
            ranges = np.where(np.isfinite(ranges), ranges, range_max)
        else:
            ranges, angles, range_max = np.zeros(0), np.zeros(0), 1.0
        now = self._now()
        chirps, self.chirps = self.chirps, []
        return Perception(t=now, x=pos.x, y=pos.y, yaw=quat_to_yaw(o.pose.pose.orientation),
                          vx=tw.linear.x, vy=tw.linear.y, omega=tw.angular.z, ranges=ranges,
                          ray_angles=angles, range_max=range_max, light=self.light,
                          on_target=self.on_target, neighbours=dict(self.neighbours), chirps=chirps,
                          cliff=self.cliff)

    def _control(self) -> None:
        if self.odom is None:
            return
        now = self._now()
        stale = [i for i, n in self.neighbours.items() if now - n.stamp > 4 * self.behaviour.neighbour_ttl]
        for i in stale:
            del self.neighbours[i]
        action = self.controller.step(self._perception())
        self.last_action = action
        self._log_probe()
        if self.assembly is not None:
            self._log_assembly()
            for other, attach in self.assembly.link_requests:
                self._request_link(int(other), bool(attach))
        self._update_trail(*self._own_xy(), action.state)
        cmd = Twist()
        cmd.linear.x, cmd.angular.z = float(action.v), float(action.omega)
        self.cmd_pub.publish(cmd)
        x, y = self._own_xy()
        for c in action.chirps:
            msg = Chirp(sender_id=self.robot_id, x=x, y=y, origin_id=int(c.origin), seq=int(c.seq),
                        kind=int(c.kind), target_radius=float(c.target_radius),
                        strength=float(min(max(c.strength, 0.0), 1.0)), hops=int(min(c.hops, 255)))
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.header.frame_id = "world"
            msg.target.x, msg.target.y = float(c.target_x), float(c.target_y)
            self.chirp_pub.publish(msg)

    def _request_link(self, other: int, attach: bool) -> None:
        """Ask the world for a physical link (or its release); the answer goes back to layer 5."""
        key = (other, attach)
        if key in self._link_pending or not self.link_client.service_is_ready():
            return  # asked already, or the world's service is not matched yet: layer 5 asks again
        self._link_pending.add(key)
        req = Link.Request(robot_a=self.robot_id, robot_b=other, attach=attach)

        def done(fut) -> None:
            self._link_pending.discard(key)
            res = fut.result() if fut.exception() is None else None
            ok = bool(res is not None and res.success)
            self.assembly.link_result(other, attach, ok)
            self.get_logger().info(f"link {'attach' if attach else 'detach'} {self.robot_id}-{other}: "
                                   f"{'ok' if ok else (res.message if res is not None else fut.exception())}")

        self.link_client.call_async(req).add_done_callback(done)

    _assembly_phase = None

    def _log_assembly(self) -> None:
        """Layer 5's phase changes, with the call it follows (what a failed crossing is read from)."""
        a = self.assembly
        if a.phase == self._assembly_phase:
            return
        self._assembly_phase = a.phase
        x, y = self._own_xy()
        call = (f", call of robot {a.call.origin} meeting at ({a.call.mx:.2f}, {a.call.my:.2f})"
                if a.call is not None else "")
        self.get_logger().info(f"assembly {a.phase.value} at ({x:.2f}, {y:.2f}) t {self._now():.1f}{call}, "
                               f"links {sorted(a.links)}")

    _probe_key = (0, 0, False)

    def _log_probe(self) -> None:
        """The finder's probe, phase by phase, in the robot's log (what a failed run is read from)."""
        m = self.controller.memory
        pr = m.probe
        key = (int(pr.phase), pr.retries, m.target is not None)
        if key == self._probe_key:
            return
        self._probe_key = key
        x, y = self._own_xy()
        where = f"at ({x:.2f}, {y:.2f}) t {self._now():.1f}"
        if pr.phase == ProbePhase.DONE and pr.estimate is not None:
            cx, cy, r = pr.estimate
            self.get_logger().info(f"probe done {where}: disc centre ({cx:.2f}, {cy:.2f}) r {r:.2f}, "
                                   f"{pr.retries} retries")
        else:
            self.get_logger().info(f"probe {pr.phase.name.lower()} {where}, retries {pr.retries}, "
                                   f"target {'known' if m.target is not None else 'unknown'}")

    def _publish_state(self) -> None:
        if self.odom is None:
            return
        o = self.odom
        m = RobotState(robot_id=self.robot_id, x=o.pose.pose.position.x, y=o.pose.pose.position.y)
        m.header.stamp = o.header.stamp
        m.header.frame_id = "world"
        m.pose = o.pose.pose
        m.velocity = o.twist.twist
        m.fitness = float(self.light)
        a = self.last_action
        st = a.state if a is not None else {}
        # a robot probing the disc claims it even while briefly off it (docs/behaviour.md)
        m.on_target = bool(st.get("on_target", self.on_target))
        m.layer = int(a.layer) if a is not None else RobotState.LAYER_WANDER
        m.best_x = float(st.get("best_x", math.nan))
        m.best_y = float(st.get("best_y", math.nan))
        m.best_fitness = float(st.get("fitness", math.nan))
        tx, ty = float(st.get("target_x", math.nan)), float(st.get("target_y", math.nan))
        m.target_known = math.isfinite(tx) and math.isfinite(ty)
        m.target_x, m.target_y = (tx, ty) if m.target_known else (0.0, 0.0)
        m.target_radius = float(st.get("target_radius", 0.0) or 0.0)
        m.perimeter_angle = float(st.get("perimeter_angle", math.nan))
        m.links = [int(i) for i in st.get("links", [])]
        hv = st.get("heading_vote", math.nan)
        m.heading_vote = float(hv) if hv is not None else math.nan
        self.pose_pub.publish(m)

    def _publish_status(self) -> None:
        h = self.hood
        m = RobotStatus(robot_id=self.robot_id, delivered=h.delivered, out_of_range=h.out_of_range,
                        rejected=h.rejected, filter_updates=self.box.updates,
                        neighbours=h.recent(self._now()), heard=sorted(h.heard)[:1024])
        m.header.stamp = self.get_clock().now().to_msg()
        self.status_pub.publish(m)

    def summary(self) -> str:
        h = self.hood
        reasons = ", ".join(f"{k}: {v}" for k, v in sorted(h.reject_reasons.items())) or "none"
        return (f"robot {self.robot_id}: delivered {h.delivered}, out of range {h.out_of_range}, "
                f"rejected {h.rejected} ({reasons}), filter updates {self.box.updates}, "
                f"heard {sorted(h.heard)}; pheromone: {len(self.pheromone.as_dict())} edges, merged "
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
    argv = list(sys.argv if args is None else args)
    nodes: list[RobotNode] = []
    try:
        ids, argv = split_group_args(argv)
        rclpy.init(args=argv)
        executor = rclpy.executors.SingleThreadedExecutor()
        if ids is None:
            nodes.append(RobotNode())
        else:
            own = argv[argv.index("--ros-args") + 1:] if "--ros-args" in argv else []
            for i in ids:
                cli = ["--ros-args", *own, "-p", f"robot_id:={i}", "-r", f"__ns:=/robot_{i}"]
                nodes.append(RobotNode(cli_args=cli, use_global_arguments=False))
        for n in nodes:
            executor.add_node(n)
        executor.spin()
    except ParameterError as e:
        print(f"robot: invalid parameter: {e}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for node in nodes:
            print(node.summary(), file=sys.stderr, flush=True)
            try:
                node.cmd_pub.publish(Twist())  # leave the body stopped
            except Exception:  # noqa: BLE001 - the context may already be gone at shutdown
                pass
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
