"""The markers node as its own process over real DDS: ground truth and a robot's state in, MarkerArray out."""
from __future__ import annotations

import sys

from builtin_interfaces.msg import Time
from collabots_msgs.msg import RobotState, SwarmGroundTruth
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_probe import probe_node
from std_msgs.msg import Header
from visualization_msgs.msg import Marker, MarkerArray

from collabots_ros.viz import palette


def markers_cmd(*params: str) -> list[str]:
    ros = [x for p in params for x in ("-p", p)]
    return [sys.executable, "-m", "collabots_ros.nodes.markers", "--ros-args", "-p", "scenario:=default", *ros]


def test_markers_node_draws_the_robots_it_is_told_about(ros_env, procs):
    child = procs.start("markers", markers_cmd("rate:=5.0"), env=ros_env)
    got: list[MarkerArray] = []
    with probe_node(ros_env) as node:
        node.create_subscription(MarkerArray, "/swarm/markers", got.append,
                                 QoSProfile(depth=20, reliability=ReliabilityPolicy.RELIABLE))
        truth_pub = node.create_publisher(SwarmGroundTruth, "/world/ground_truth", 10)
        pose_pub = node.create_publisher(RobotState, "/swarm/pose", 10)
        tick = [0]

        def send() -> None:
            t = 0.2 * tick[0]
            tick[0] += 1
            pose_pub.publish(RobotState(robot_id=7, layer=RobotState.LAYER_PERIMETER, x=2.0, y=3.0))
            truth_pub.publish(SwarmGroundTruth(header=Header(stamp=Time(sec=int(t), nanosec=int(t % 1 * 1e9)),
                                                             frame_id="world"),
                                               robot_ids=[7, 8], x=[2.0, 1.0], y=[3.0, 1.0], yaw=[0.0, 1.0],
                                               vx=[0.0, 0.0], vy=[0.0, 0.0]))

        node.create_timer(0.1, send)

        def coloured_body() -> bool:
            return any(m.ns == "robots" and m.id == 7 and abs(m.color.g - palette.LAYER_COLOURS[4][1]) < 1e-6
                       for a in got for m in a.markers)

        assert node.spin_until(coloured_body, timeout=40.0), (
            f"no perimeter-coloured body for robot 7 in {len(got)} marker arrays\n{child.log_tail(20)}")
    markers = [m for a in got for m in a.markers]
    assert {m.ns for m in markers} >= {"arena", "obstacles", "targets", "ring", "robots", "headings"}
    assert all(m.header.frame_id == "world" for m in markers)
    body8 = next(m for m in markers if m.ns == "robots" and m.id == 8 and m.action == Marker.ADD)
    assert (body8.pose.position.x, body8.pose.position.y) == (1.0, 1.0)
    assert child.alive()


def test_markers_node_refuses_a_parameter_out_of_range(ros_env, procs):
    child = procs.start("markers_bad", markers_cmd("rate:=500.0"), env=ros_env)
    child.proc.wait(timeout=60)
    child.expected_exit = True
    assert child.proc.returncode == 2
    err = [line for line in child.log_tail(10).splitlines() if line.startswith("markers:")]
    assert err and "rate" in err[0] and "out of range" in err[0], child.log_tail(10)
