"""The free-running world's robots: one set of sensor topics and a cmd_vel subscription per robot, the sensors
published at their rates, the commands taken at each tick, the clock held at 0 until every robot is up, and the
loop that steps the physics on its own pace. Part of nodes/world.py's WorldNode."""
from __future__ import annotations

import math
import time

import rclpy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Illuminance, LaserScan, Range
from std_msgs.msg import Bool

from collabots_ros.nodes import convert, world_convert
from collabots_ros.nodes.convert import to_time
from collabots_ros.nodes.world_pace import Pace
from collabots_ros.sim.sensors import RAY_OFFSET

SENSOR_QOS = qos_profile_sensor_data


class WorldRobots:
    """The free-running side of WorldNode."""

    def _open_robot(self, rid: int, quiet) -> None:
        """Robot rid's sensor publishers (without QoS event handlers: quiet) and its cmd_vel subscription."""
        ns = f"/robot_{rid}"
        g = self.guard.wrap
        self.pubs[rid] = tuple(self.create_publisher(t, f"{ns}/{name}", SENSOR_QOS, event_callbacks=quiet)
                               for t, name in ((Odometry, "odom"), (LaserScan, "proximity"),
                                               (Illuminance, "light"), (Bool, "ground"), (Range, "cliff")))
        self.create_subscription(Twist, f"{ns}/cmd_vel", g(self._cmd_cb(rid), "cmd_vel"), 10,
                                 event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False))

    def _cmd_cb(self, rid: int):
        def cb(msg: Twist) -> None:
            v, w = msg.linear.x, msg.angular.z
            if not (math.isfinite(v) and math.isfinite(w)):
                self.rejected_cmds += 1
                return
            with self.lock:  # run() takes and clears the commands under it, in the main thread
                self.commands[rid] = (v, w)
        return cb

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
                odom_pub.publish(convert.odometry(rid, stamp, *w.odometry(rid, self.rng)))
            if due["proximity"]:
                # ranges from the body centre (the rays start just outside the hull)
                scan_pub.publish(world_convert.proximity_scan(rid, stamp, w.ray_angles, scans[k] + r + RAY_OFFSET,
                                                        r, r + RAY_OFFSET + w.params.proximity_range))
            if due["light"]:
                light_pub.publish(world_convert.illuminance(rid, stamp, w.light(rid, self.rng)))
            if due["ground"]:
                ground_pub.publish(Bool(data=w.ground(rid)))
                cliff_pub.publish(world_convert.cliff_range(rid, stamp, drops[k], w.params.cliff_range))
        if due["ground_truth"]:
            self.truth_pub.publish(world_convert.ground_truth(stamp, ids, w.ground_truth_all()))
        return due["status"]

    def wait_for_robots(self, timeout: float) -> None:
        """Hold the clock until every robot node is up (it sends cmd_vel once it has odometry)."""
        if timeout <= 0:
            return
        end = time.monotonic() + timeout
        heard: set[int] = set()
        next_log = time.monotonic() + 5.0
        while rclpy.ok() and time.monotonic() < end:
            with self.lock:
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

    def run_free(self) -> None:
        """Free-running: step the physics tick by tick, paced to real_time_factor, until the duration."""
        w = self.world
        self.wait_for_robots(float(self.p["wait_for_robots"]))
        tick = 1.0 / float(self.p["tick_rate"])
        steps_per_tick = max(1, round(tick / w.params.time_step))
        tick = steps_per_tick * w.params.time_step
        duration = float(self.p["duration"])
        pace = Pace(self.rtf_target)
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
                self._update_gates(t)
                if self.clock_due(t):
                    self.clock_pub.publish(Clock(clock=to_time(t)))
                status_due = self.publish_sensors(t)
            if status_due:
                rtf, wall = pace.achieved(t)
                active = len(w.commanded_ids())
                self.publish_status(t, wall, rtf, active)
                self.get_logger().info(f"sim {t:7.1f} s  real-time factor {rtf:5.2f}  robots active "
                                       f"{active}/{len(w.robot_ids)}")
            pace.wait(t, self.rtf_target)
