"""A robot process: one robot node, or several in one process (`robot --ids 0,1,2`, one DDS participant, one
set of swarm subscriptions and one lockstep driver for them all), spun until a signal or a stop, then each
node's summary and a stopped body. nodes/robot.py's main runs it with RobotNode."""
from __future__ import annotations

import sys

import rclpy
import rclpy.executors
from collabots_msgs.msg import StepCommand
from geometry_msgs.msg import Twist

from collabots_ros.node_params import ParameterError
from collabots_ros.nodes.filtered import FanOut
from collabots_ros.nodes.shutdown import quiet_stop, ros_init, stopping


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


def run(args: list[str] | None, node_cls) -> int:
    """The process's life: node_cls is RobotNode (nodes/robot.py)."""
    argv = list(sys.argv if args is None else args)
    nodes: list = []
    with quiet_stop(lambda: _close(nodes)):
        try:
            ids, argv = split_group_args(argv)
            if (err := ros_init("robot", args=argv)) is not None:
                print(err, file=sys.stderr)
                return 2
            executor = rclpy.executors.SingleThreadedExecutor()
            if ids is None:
                nodes.append(node_cls())
            else:
                own = argv[argv.index("--ros-args") + 1:] if "--ros-args" in argv else []
                fanout = FanOut()  # one set of swarm subscriptions for the whole group
                driver = None  # lockstep: one driver for the group, made by the first node
                for i in ids:
                    cli = ["--ros-args", *own, "-p", f"robot_id:={i}", "-r", f"__ns:=/robot_{i}"]
                    nodes.append(node_cls(fanout=fanout, driver=driver, cli_args=cli, use_global_arguments=False))
                    driver = nodes[-1].driver if nodes[-1].lockstep else None
            for n in nodes:
                executor.add_node(n)
            if nodes[0].lockstep:  # the process's lockstep driver takes the world's Steps itself
                nodes[0].driver.spin(executor)
            else:
                executor.spin()
        except ParameterError as e:
            print(f"robot: invalid parameter: {e}", file=sys.stderr)
            return 2
    return 0


def _close(nodes: list) -> None:
    """Every node's LEAVE, summary and stopped body, then their destruction and shutdown, without a traceback
    whatever signal arrives meanwhile."""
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
    # every summary first: destroying a node takes a while in a large swarm (its endpoints are unannounced),
    # and a process of 125 nodes told to stop got out 8 summaries before the launcher's SIGKILL
    for node in nodes:
        try:
            node.destroy_node()
        except Exception:  # noqa: BLE001, S110
            pass
    rclpy.try_shutdown()
