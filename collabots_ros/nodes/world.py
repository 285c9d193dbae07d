"""The world node: pybullet physics and the robots' sensors. It takes no decision for any robot.

    ros2 run collabots_ros world --ros-args -p scenario:=default -p real_time_factor:=1.0

Publishes /clock (sim time), per robot /robot_<id>/{odom, proximity, light, ground, cliff}, /world/status and
/world/ground_truth (for the measurement component only); drives each body from /robot_<id>/cmd_vel;
serves /world/link (collabots_msgs/srv/Link) for self-assembly links between touching bodies.
"""
from __future__ import annotations

import dataclasses
import math
import sys
import threading
import time

import numpy as np
import rclpy
import rclpy.executors
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from builtin_interfaces.msg import Time
from collabots_msgs.msg import SwarmGroundTruth, WorldStatus
from collabots_msgs.srv import Link
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Illuminance, LaserScan, Range
from std_msgs.msg import Bool

from collabots_ros.config_paths import find_scenario
from collabots_ros.node_params import ParameterError, ParamSpec, dataclass_specs, declare_all
from collabots_ros.sim.physics import World, WorldParams
from collabots_ros.sim.scenario import ScenarioError, load_scenario
from collabots_ros.sim.sensors import RAY_OFFSET

WORLD_NODE_PARAMS: list[ParamSpec] = [
    ParamSpec("scenario", "default", None, None, "scenario name (config/scenarios/<name>.yaml) or a path"),
    ParamSpec("robot_count", 0, 0, 500, "robots to spawn; 0 = the scenario's count"),
    ParamSpec("gui", False, None, None, "open the pybullet GUI (needs a display)"),
    ParamSpec("real_time_factor", 1.0, 0.0, 1000.0, "sim seconds per wall second; 0 = as fast as possible"),
    ParamSpec("duration", 0.0, 0.0, 1e7, "sim seconds to run, then exit; 0 = until stopped"),
    ParamSpec("seed", 0, 0, 2**31 - 1, "seed of the sensor noise"),
    ParamSpec("tick_rate", 50.0, 5.0, 1000.0, "Hz (sim); /clock and command application rate"),
    ParamSpec("odom_rate", 10.0, 0.1, 200.0, "Hz (sim); odometry per robot"),
    ParamSpec("proximity_rate", 10.0, 0.1, 200.0, "Hz (sim); proximity scan per robot"),
    ParamSpec("light_rate", 5.0, 0.1, 200.0, "Hz (sim); light sensor per robot"),
    ParamSpec("ground_rate", 5.0, 0.1, 200.0, "Hz (sim); ground (target area) sensor per robot"),
    ParamSpec("ground_truth_rate", 5.0, 0.1, 200.0, "Hz (sim); /world/ground_truth for the measurement"),
    ParamSpec("status_rate", 1.0, 0.1, 50.0, "Hz (sim); /world/status"),
    ParamSpec("wait_for_robots", 0.0, 0.0, 600.0,
              "wall s to hold sim time at 0 until every robot has sent a cmd_vel; 0 = start at once"),
]
# the physics/body parameters are WorldParams' fields, same names
PHYSICS_PARAMS: list[ParamSpec] = dataclass_specs(WorldParams, note="body/physics (docs/simulation.md)")

SENSOR_QOS = qos_profile_sensor_data
CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)


def to_time(t: float) -> Time:
    sec = int(math.floor(t))
    return Time(sec=sec, nanosec=int(round((t - sec) * 1e9)) % 1_000_000_000)


def yaw_quat(yaw: float) -> tuple[float, float]:
    return math.sin(yaw / 2.0), math.cos(yaw / 2.0)


class Every:
    """Fires once per period of sim time (no drift: the next due time advances by whole periods)."""

    def __init__(self, rate: float):
        self.period = 1.0 / rate
        self.due = 0.0

    def __call__(self, t: float) -> bool:
        if t + 1e-9 < self.due:
            return False
        self.due += self.period * max(1, math.floor((t - self.due) / self.period) + 1)
        return True


class WorldNode(Node):
    def __init__(self) -> None:
        super().__init__("world")
        p = declare_all(self, WORLD_NODE_PARAMS + PHYSICS_PARAMS)
        self.p = p
        try:
            scenario = load_scenario(find_scenario(p["scenario"]))
            n = int(p["robot_count"])
            if n and n != scenario.robots.count:
                if scenario.robots.start is None:
                    raise ValueError(f"robot_count {n}: scenario {scenario.name} places exactly "
                                     f"{scenario.robots.count} robots (robots.positions, no robots.start)")
                scenario = dataclasses.replace(scenario, robots=dataclasses.replace(
                    scenario.robots, count=n, positions=None))
            wp = WorldParams(**{f.name: p[f.name] for f in dataclasses.fields(WorldParams)})
            self.world = World(scenario, wp, gui=bool(p["gui"]))
        except (ScenarioError, FileNotFoundError, ValueError) as e:
            raise ParameterError(str(e)) from None
        self.scenario = scenario
        self.ids = self.world.spawn_robots()
        self.rng = np.random.default_rng(int(p["seed"]))
        self.lock = threading.Lock()
        self.commands: dict[int, tuple[float, float]] = {}
        self.last_cmd_wall: dict[int, float] = {}

        self.clock_pub = self.create_publisher(Clock, "/clock", CLOCK_QOS)
        self.status_pub = self.create_publisher(WorldStatus, "/world/status", 10)
        self.truth_pub = self.create_publisher(SwarmGroundTruth, "/world/ground_truth", 10)
        self.pubs: dict[int, tuple] = {}
        for rid in self.ids:
            ns = f"/robot_{rid}"
            self.pubs[rid] = (self.create_publisher(Odometry, f"{ns}/odom", SENSOR_QOS),
                              self.create_publisher(LaserScan, f"{ns}/proximity", SENSOR_QOS),
                              self.create_publisher(Illuminance, f"{ns}/light", SENSOR_QOS),
                              self.create_publisher(Bool, f"{ns}/ground", SENSOR_QOS),
                              self.create_publisher(Range, f"{ns}/cliff", SENSOR_QOS))
            self.create_subscription(Twist, f"{ns}/cmd_vel", self._cmd_cb(rid), 10)
        self.create_service(Link, "/world/link", self._on_link)
        self.sched = {k: Every(p[f"{k}_rate"]) for k in ("odom", "proximity", "light", "ground",
                                                          "ground_truth", "status")}
        self.rejected_cmds = 0
        self.get_logger().info(
            f"world up: scenario {scenario.name} ({scenario.source}), {len(self.ids)} robots, "
            f"time step {wp.time_step:.4f} s, real_time_factor {p['real_time_factor']}")

    # --- inputs ----------------------------------------------------------------------------------
    def _cmd_cb(self, rid: int):
        def cb(msg: Twist) -> None:
            v, w = msg.linear.x, msg.angular.z
            if not (math.isfinite(v) and math.isfinite(w)):
                self.rejected_cmds += 1
                return
            self.commands[rid] = (v, w)
        return cb

    def _on_link(self, req: Link.Request, res: Link.Response) -> Link.Response:
        with self.lock:
            if req.attach:
                res.success, res.message = self.world.attach(int(req.robot_a), int(req.robot_b))
            else:
                res.success = self.world.detach(int(req.robot_a), int(req.robot_b))
                res.message = (f"robots {req.robot_a} and {req.robot_b} released" if res.success
                               else f"robots {req.robot_a} and {req.robot_b} were not linked")
        self.get_logger().info(f"link request {req.robot_a}-{req.robot_b} attach={req.attach}: {res.message}")
        return res

    # --- outputs ---------------------------------------------------------------------------------
    def publish_sensors(self, t: float) -> bool:
        """Publish every sensor that is due at sim time t; True when a status report is due too."""
        w, stamp = self.world, to_time(t)
        due = {k: s(t) for k, s in self.sched.items()}
        ids = w.robot_ids
        if due["proximity"] and ids:
            scans = w.proximity_many(ids, self.rng)
        r = w.params.robot_radius
        # the cliff (drop) sensor is a ground sensor too: same rate, one ray batch for all robots
        drops = w.cliff_many(ids) if due["ground"] and ids else None
        for k, rid in enumerate(ids):
            odom_pub, scan_pub, light_pub, ground_pub, cliff_pub = self.pubs[rid]
            if due["odom"]:
                x, y, yaw, vx, vy, wz = w.odometry(rid, self.rng)
                m = Odometry()
                m.header.stamp, m.header.frame_id, m.child_frame_id = stamp, "world", f"robot_{rid}/base_link"
                m.pose.pose.position.x, m.pose.pose.position.y = x, y
                m.pose.pose.orientation.z, m.pose.pose.orientation.w = yaw_quat(yaw)
                m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.angular.z = vx, vy, wz
                odom_pub.publish(m)
            if due["proximity"]:
                s = LaserScan()
                s.header.stamp, s.header.frame_id = stamp, f"robot_{rid}/base_link"
                angles = w.ray_angles
                s.angle_min = float(angles[0])
                s.angle_increment = float(angles[1] - angles[0]) if len(angles) > 1 else 0.0
                s.angle_max = float(angles[-1])
                # ranges from the body centre (the rays start just outside the hull)
                s.range_min, s.range_max = r, r + RAY_OFFSET + w.params.proximity_range
                s.ranges = (scans[k] + r + RAY_OFFSET).astype(float).tolist()
                scan_pub.publish(s)
            if due["light"]:
                li = Illuminance()
                li.header.stamp, li.header.frame_id = stamp, f"robot_{rid}/base_link"
                li.illuminance = w.light(rid, self.rng)
                light_pub.publish(li)
            if due["ground"]:
                ground_pub.publish(Bool(data=w.ground(rid)))
                c = Range()
                c.header.stamp, c.header.frame_id = stamp, f"robot_{rid}/cliff"
                c.radiation_type = Range.INFRARED
                c.field_of_view = 0.0  # one ray, straight down the body's -z, cliff_ahead in front of the centre
                # range = the floor's distance below the bottom face (the drop); max_range = nothing within reach
                c.min_range, c.max_range = 0.0, float(w.params.cliff_range)
                c.range = float(drops[k])
                cliff_pub.publish(c)
        if due["ground_truth"]:
            gt = w.ground_truth_all()
            m = SwarmGroundTruth()
            m.header.stamp, m.header.frame_id = stamp, "world"
            m.robot_ids = ids
            m.x, m.y, m.yaw = (gt[ids, 0].tolist(), gt[ids, 1].tolist(), gt[ids, 2].tolist())
            m.vx, m.vy = gt[ids, 3].tolist(), gt[ids, 4].tolist()
            self.truth_pub.publish(m)
        return due["status"]

    def publish_status(self, t: float, wall: float, rtf: float, active: int) -> None:
        m = WorldStatus(sim_time=t, wall_time=wall, real_time_factor=rtf,
                        target_real_time_factor=float(self.p["real_time_factor"]),
                        robots_spawned=len(self.ids), robots_active=active)
        m.header.stamp = to_time(t)
        links = sorted(self.world.links())
        m.links_a, m.links_b = [a for a, _ in links], [b for _, b in links]
        self.status_pub.publish(m)

    def wait_for_robots(self, timeout: float) -> None:
        """Hold the clock until every robot node is up (it sends cmd_vel once it has odometry)."""
        if timeout <= 0:
            return
        end = time.monotonic() + timeout
        heard: set[int] = set()
        next_log = time.monotonic() + 5.0
        while rclpy.ok() and time.monotonic() < end:
            heard |= set(self.commands)
            if len(heard) >= len(self.ids):
                break
            with self.lock:
                self.clock_pub.publish(Clock(clock=to_time(0.0)))
                self.publish_sensors(0.0)
                for s in self.sched.values():
                    s.due = 0.0
            if time.monotonic() >= next_log:
                next_log += 5.0
                self.get_logger().info(f"waiting for robots: {len(heard)}/{len(self.ids)} up")
            time.sleep(0.1)
        self.get_logger().info(f"starting the clock with {len(heard)}/{len(self.ids)} robots up")

    # --- the loop --------------------------------------------------------------------------------
    def run(self) -> None:
        w = self.world
        self.wait_for_robots(float(self.p["wait_for_robots"]))
        tick = 1.0 / float(self.p["tick_rate"])
        steps_per_tick = max(1, round(tick / w.params.time_step))
        tick = steps_per_tick * w.params.time_step
        rtf_target = float(self.p["real_time_factor"])
        duration = float(self.p["duration"])
        wall0 = time.monotonic()
        last_wall, last_sim = wall0, 0.0
        while rclpy.ok():
            t = w.sim_time
            if duration and t >= duration:
                break
            with self.lock:
                for rid, (v, om) in list(self.commands.items()):
                    if rid in w.robot_ids:
                        w.set_command(rid, v, om)  # stamped now; the cmd_timeout stops silent robots
                self.commands.clear()
                w.step(steps_per_tick)
                t = w.sim_time
                self.clock_pub.publish(Clock(clock=to_time(t)))
                status_due = self.publish_sensors(t)
            if status_due:
                now = time.monotonic()
                rtf = (t - last_sim) / max(now - last_wall, 1e-9)
                last_wall, last_sim = now, t
                active = len(w.commanded_ids())
                self.publish_status(t, now - wall0, rtf, active)
                self.get_logger().info(f"sim {t:7.1f} s  real-time factor {rtf:5.2f}  robots active "
                                       f"{active}/{len(w.robot_ids)}")
            if rtf_target > 0:
                lag = (wall0 + t / rtf_target) - time.monotonic()
                if lag > 0:
                    time.sleep(lag)


def _spin_quietly(executor) -> None:
    try:
        executor.spin()
    except (ExternalShutdownException, KeyboardInterrupt, rclpy.executors.ShutdownException):
        pass
    except Exception:  # noqa: BLE001 - the context going away under the spinner at shutdown
        if rclpy.ok():
            raise


def main(args: list[str] | None = None) -> int:
    rclpy.init(args=args)
    node = None
    executor = SingleThreadedExecutor()
    spinner = None
    try:
        node = WorldNode()
        executor.add_node(node)
        spinner = threading.Thread(target=_spin_quietly, args=(executor,), daemon=True)
        spinner.start()
        node.run()
    except ParameterError as e:
        print(f"world: {e}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.world.close()
            print(f"world: stopped at sim time {node.world.sim_time:.1f} s", file=sys.stderr, flush=True)
        executor.shutdown(timeout_sec=1.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
