"""A robot node's executor entities: no default QoS-event handlers unless qos_event_warnings is set."""
from ros_probe import robot_node


def _waitables(ros_env, *params: str) -> int:
    with robot_node(ros_env, "lockstep:=false", *params) as node:
        return len(list(node.waitables))


def test_default_robot_has_no_qos_event_handlers_and_the_parameter_brings_them_back(ros_env):
    quiet = _waitables(ros_env)
    loud = _waitables(ros_env, "qos_event_warnings:=true")
    # 5 sensor subscriptions and 5 publishers, each with rclpy's incompatible-QoS and incompatible-type handlers
    assert loud - quiet >= 10 and quiet < loud / 3, (quiet, loud)
