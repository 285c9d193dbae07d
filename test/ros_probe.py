"""An rclpy node inside the test process, on the test's isolated domain (its own rclpy Context)."""
from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable

import rclpy
from rclpy.executors import SingleThreadedExecutor

from collabots_ros.processes import apply_dds_env


@contextlib.contextmanager
def robot_node(ros_env: dict[str, str], *params: str):
    """A RobotNode (namespace /robot_0) with these NAME:=VALUE parameters, in its own rclpy Context."""
    from collabots_ros.nodes.robot import RobotNode
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(ros_env["ROS_DOMAIN_ID"]))
    try:
        args = ["--ros-args", *(a for p in params for a in ("-p", p))] if params else None
        node = RobotNode(context=ctx, cli_args=args, namespace="/robot_0")
        try:
            yield node
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


@contextlib.contextmanager
def probe_node(ros_env: dict[str, str], name: str = "test_probe"):
    old = dict(os.environ)
    apply_dds_env(ros_env)  # the children's transports and discovery (UDP only, no shared memory)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(ros_env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node(name, context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    node.spin_until = lambda cond, timeout: spin_until(ex, cond, timeout)  # type: ignore[attr-defined]
    try:
        yield node
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        apply_dds_env(old)


def spin_until(ex, cond: Callable[[], bool], timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.05)
        if cond():
            return True
    return cond()
