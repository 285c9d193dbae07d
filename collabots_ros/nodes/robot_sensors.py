"""A robot node's own sensors: odometry, proximity, light, ground and cliff from the world node in its namespace
(free-running: five topics, a callback or a poll each; in lockstep: one SensorFrame a period, read by
robot_clock's lockstep_frame). Part of nodes/robot.py's RobotNode."""
from __future__ import annotations

import math

from collabots_msgs.msg import SensorFrame
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Illuminance, LaserScan, Range
from std_msgs.msg import Bool

from collabots_ros.nodes import convert
from collabots_ros.nodes.lockstep import FRAME_QOS, FrameReader
from collabots_ros.nodes.polled import Latest, Polled, polled_subscription


class RobotSensors:
    """The sensor side of RobotNode: its readings (odom, scan, light, on_target, cliff) and how they arrive."""

    def renew_frames(self) -> None:
        """Lockstep, before the first period: the SensorFrame reader made anew (a new reader, announced to the
        world again), for one that never got a frame (nodes/lockstep.py, LockstepDriver.renew_stalled)."""
        old, self.frames.sub = self.frames.sub, self._frame_subscription()
        self.destroy_subscription(old)

    def _frame_subscription(self):
        return polled_subscription(self, self.polled, SensorFrame, "sensors", FRAME_QOS, self._sub_events)

    def _open_sensors(self, poll: bool, sub_events) -> None:
        """The readings before the first one, and the subscriptions (poll: read at the control tick,
        odometry first as it moves the filter box, and while sim time stands at 0 by the wall-clock tick,
        as a waiting world needs to hear "up")."""
        self.odom: Odometry | None = None
        self.scan: LaserScan | None = None
        self.light = 0.0
        self.on_target = False
        self.cliff = math.nan  # m of drop ahead (nan until the world's cliff sensor is heard)
        g = self.guard.wrap
        self.polled = Polled() if poll else None  # None: every sample wakes the executor
        self.sensors: list[Latest] = []
        # lockstep: one SensorFrame per period instead of the five sensor topics
        self._sub_events = sub_events
        self.frames = FrameReader(self._frame_subscription()) if self.lockstep else None
        for msg_type, topic, cb in (() if self.lockstep else (
                (Odometry, "odom", self._on_odom), (Range, "cliff", self._on_cliff),
                (LaserScan, "proximity", self._on_scan), (Illuminance, "light", self._on_light),
                (Bool, "ground", self._on_ground))):
            if self.polled is not None:
                sub = polled_subscription(self, self.polled, msg_type, topic, qos_profile_sensor_data, sub_events)
                self.sensors.append(Latest(sub, msg_type, g(cb), self.hood.reject))
            else:
                self.create_subscription(msg_type, topic, g(cb), qos_profile_sensor_data, event_callbacks=sub_events)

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

    def _on_scan(self, msg: LaserScan) -> None:
        self.scan = msg

    def _on_light(self, msg: Illuminance) -> None:
        self.light = convert.light_reading(msg)

    def _on_cliff(self, msg: Range) -> None:
        self.cliff = convert.cliff_reading(msg)

    def _on_ground(self, msg: Bool) -> None:
        self.on_target = bool(msg.data)

    def _take_sensors(self) -> None:
        for sensor in self.sensors:
            sensor.poll()
