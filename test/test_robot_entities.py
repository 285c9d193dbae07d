"""A robot node's executor entities: no default QoS-event handlers unless qos_event_warnings is set."""
import rclpy
from collabots_ros.nodes.robot import RobotNode


def _waitables(ros_env, *params: str) -> int:
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(ros_env["ROS_DOMAIN_ID"]))
    try:
        args = ["--ros-args", *(a for p in params for a in ("-p", p))] if params else None
        node = RobotNode(context=ctx, cli_args=args, namespace="/robot_0")
        try:
            return len(list(node.waitables))
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_default_robot_has_no_qos_event_handlers_and_the_parameter_brings_them_back(ros_env):
    quiet = _waitables(ros_env)
    loud = _waitables(ros_env, "qos_event_warnings:=true")
    # 5 sensor subscriptions and 5 publishers, each with rclpy's incompatible-QoS and incompatible-type handlers
    assert loud - quiet >= 10 and quiet < loud / 3, (quiet, loud)
