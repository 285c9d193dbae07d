"""Parameters set on running nodes over real DDS (rcl_interfaces/srv/SetParameters, as `ros2 param set`):
a robot's comm_range widens what it hears, a read-only robot_id and an invalid behaviour set are refused
with their reasons; the world's real_time_factor changes its pace (slowed to 0.2), its read-only tick_rate is refused.

One world (test/data/neighbours.yaml) and one robot process (robot 0 at (1, 1)), free-running; the test node
speaks as a neighbour 40 standing 1.0 m from robot 0, outside its initial comm_range of 0.4 m.
"""
import sys
import time
from pathlib import Path

import pytest
from collabots_msgs.msg import RobotState, RobotStatus, WorldStatus
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.parameter import Parameter
from ros_probe import probe_node

SCENARIO = Path(__file__).resolve().parent.parent / "data" / "neighbours.yaml"
pytestmark = pytest.mark.timeout(240)


def _set(node, client, name, value):
    """One SetParameters call; (successful, reason)."""
    assert client.wait_for_service(timeout_sec=20.0), f"{client.srv_name} not found"
    fut = client.call_async(SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()]))
    assert node.spin_until(fut.done, 20.0), f"no answer from {client.srv_name}"
    (res,) = fut.result().results
    return res.successful, res.reason


def test_set_parameters_apply_or_are_refused_with_a_reason(ros_env, procs):
    from collabots_ros.nodes.robot_swarm import POSE_QOS
    procs.start("world", [sys.executable, "-m", "collabots_ros.nodes.world", "--ros-args", "-p", f"scenario:={SCENARIO}",
                          "-p", "real_time_factor:=1.0", "-p", "lockstep:=false"], env=ros_env)
    robot = procs.start("robot_0", [sys.executable, "-m", "collabots_ros.nodes.robot", "--ros-args", "-p", "robot_id:=0",
                                    "-r", "__ns:=/robot_0", "-p", "comm_range:=0.4", "-p", "filter_margin:=0.2",
                                    "-p", "lockstep:=false",
                                    "-p", "max_speed:=0.005", "-p", "wander_speed:=0.005",
                                    "-p", "congregate_speed:=0.005", "-p", "pso_v_max:=0.005"], env=ros_env)
    status: list[RobotStatus] = []
    world: list[WorldStatus] = []
    with probe_node(ros_env, "param_setter") as node:
        node.create_subscription(RobotStatus, "/robot_0/status", status.append, 10)
        node.create_subscription(WorldStatus, "/world/status", world.append, 10)
        pose = node.create_publisher(RobotState, "/swarm/pose", POSE_QOS)
        robot_params = node.create_client(SetParameters, "/robot_0/robot/set_parameters")
        world_params = node.create_client(SetParameters, "/world/set_parameters")

        def speak_until(cond, timeout):  # neighbour 40, 1.0 m east of robot 0, at 10 Hz
            end = time.monotonic() + timeout
            while time.monotonic() < end:
                pose.publish(RobotState(robot_id=40, x=2.0, y=1.0))
                if node.spin_until(cond, 0.1):
                    return True
            return False

        assert speak_until(lambda: len(status) >= 3, 60), "robot 0 reported no status"
        assert 40 not in status[-1].heard, "heard at 1.0 m with comm_range 0.4"
        updates = status[-1].filter_updates

        assert _set(node, robot_params, "comm_range", 1.5) == (True, "")
        n = len(status)
        assert speak_until(lambda: len(status) > n and 40 in status[-1].heard, 20), status[-1]
        assert status[-1].filter_updates > updates  # a new filter box, not only the distance check

        ok, reason = _set(node, robot_params, "robot_id", 5)
        assert not ok and "read-only" in reason, reason
        ok, reason = _set(node, robot_params, "stop_distance", 0.5)  # not below avoid_distance (0.15)
        assert not ok and "stop_distance" in reason, reason
        assert _set(node, robot_params, "max_speed", 0.01) == (True, "")

        def pace(seconds):  # sim s per wall s over the next `seconds` of wall time
            node.spin_until(lambda: False, 0.5)
            t0, w0 = world[-1].sim_time, time.monotonic()
            node.spin_until(lambda: False, seconds)
            return (world[-1].sim_time - t0) / (time.monotonic() - w0)

        assert node.spin_until(lambda: len(world) >= 2, 20)
        assert world[-1].target_real_time_factor == 1.0
        # slowing down is what any load allows: the world must not run faster than the new target (a bound
        # that holds on any machine; the paces measured: test/timings.py params)
        assert _set(node, world_params, "real_time_factor", 0.2) == (True, "")
        assert node.spin_until(lambda: world[-1].target_real_time_factor == 0.2, 15)
        after = pace(6.0)
        assert 0 < after < 0.3, after
        ok, reason = _set(node, world_params, "tick_rate", 100.0)
        assert not ok and "read-only" in reason, reason
    assert robot.alive()


def test_a_keyed_robot_refuses_every_run_time_parameter_change(ros_env, procs, tmp_path):
    """With the swarm key the parameter services are no way in: anyone on the domain can call them, so a
    keyed robot refuses every set (docs/security.md) and keeps the value its params file gave it."""
    from collabots_ros.trust.swarm_key import KEYED_PARAMS_REFUSED
    key = tmp_path / "swarm.key"
    key.write_text("the swarm key of this test, 40 characters\n")
    robot = procs.start("robot_0", [sys.executable, "-m", "collabots_ros.nodes.robot", "--ros-args", "-p", "robot_id:=0",
                                    "-r", "__ns:=/robot_0", "-p", f"swarm_key_file:={key}"], env=ros_env)
    world = procs.start("world", [sys.executable, "-m", "collabots_ros.nodes.world", "--ros-args", "-p", f"scenario:={SCENARIO}",
                                  "-p", f"swarm_key_file:={key}"], env=ros_env)
    with probe_node(ros_env, "param_setter") as node:
        robot_params = node.create_client(SetParameters, "/robot_0/robot/set_parameters")
        for name, value in (("comm_range", 100.0), ("max_robot_id", 5), ("max_speed", 0.01), ("use_sim_time", True)):
            assert _set(node, robot_params, name, value) == (False, KEYED_PARAMS_REFUSED), name
        world_params = node.create_client(SetParameters, "/world/set_parameters")
        assert _set(node, world_params, "real_time_factor", 0.2) == (False, KEYED_PARAMS_REFUSED)
        get = node.create_client(GetParameters, "/robot_0/robot/get_parameters")
        assert get.wait_for_service(timeout_sec=20.0)
        fut = get.call_async(GetParameters.Request(names=["comm_range"]))
        assert node.spin_until(fut.done, 20.0)
        assert fut.result().values[0].double_value == 1.5  # config/robot.yaml's, unchanged
    assert robot.alive() and world.alive()


def test_a_lockstep_world_refuses_link_requests_from_outside(ros_env, procs):
    """In lockstep the robots' links come in their StepCommands, in the barrier's order; a /world/link call
    from anyone (a tool, an attacker) is refused with the reason, and the world goes on."""
    from collabots_msgs.srv import Link
    world = procs.start("world", [sys.executable, "-m", "collabots_ros.nodes.world", "--ros-args", "-p", f"scenario:={SCENARIO}"],
                        env=ros_env)
    with probe_node(ros_env, "linker") as node:
        link = node.create_client(Link, "/world/link")
        assert link.wait_for_service(timeout_sec=30.0), "no /world/link"
        for attach in (True, False):
            fut = link.call_async(Link.Request(robot_a=0, robot_b=1, attach=attach, hinge=False))
            assert node.spin_until(fut.done, 20.0), "no answer from /world/link"
            res = fut.result()
            assert not res.success and res.message == "lockstep: links are requested in the robots' StepCommands", res
    assert world.alive()


def test_a_keyed_free_running_world_takes_only_signed_fresh_link_requests(ros_env, procs, tmp_path):
    """Free-running, layer 5's links go through /world/link; with the swarm key the world takes a request only
    with a valid tag, stamped within 5 sim s of its clock and newer than the requester's last one."""
    from builtin_interfaces.msg import Time
    from collabots_msgs.srv import Link
    from rclpy.qos import qos_profile_sensor_data
    from rosgraph_msgs.msg import Clock

    from collabots_ros.trust import signing
    from collabots_ros.trust.swarm_key import SwarmKey
    key = tmp_path / "swarm.key"
    key.write_text("the swarm key of this test, 40 characters\n")
    world = procs.start("world", [sys.executable, "-m", "collabots_ros.nodes.world", "--ros-args", "-p", f"scenario:={SCENARIO}",
                                  "-p", "lockstep:=false", "-p", "real_time_factor:=1.0", "-p", f"swarm_key_file:={key}"],
                        env=ros_env)
    with probe_node(ros_env, "linker") as node:
        clock = []
        node.create_subscription(Clock, "/clock", lambda m: clock.append(m.clock), qos_profile_sensor_data)
        link = node.create_client(Link, "/world/link")
        assert link.wait_for_service(timeout_sec=30.0) and node.spin_until(lambda: len(clock) > 2, 30.0)

        def call(req):
            fut = link.call_async(req)
            assert node.spin_until(fut.done, 20.0), "no answer from /world/link"
            return fut.result()

        now = clock[-1]
        assert call(Link.Request(robot_a=0, robot_b=1, attach=True, stamp=now)).message == "swarm key: unsigned request"
        assert call(Link.Request(robot_a=0, robot_b=1, attach=True, stamp=now, mac=[0] * 32)).message == "swarm key: bad MAC"
        signed = signing.sign_link(SwarmKey.from_file(key), Link.Request(robot_a=0, robot_b=1, attach=False, stamp=now))
        first = call(signed)
        assert not first.message.startswith("swarm key"), first  # the world's own answer (they were not linked)
        assert call(signed).message == "swarm key: replayed or reordered request"
        stale = signing.sign_link(SwarmKey.from_file(key), Link.Request(robot_a=2, robot_b=1, attach=True,
                                                                          stamp=Time(sec=now.sec + 60)))
        assert call(stale).message == "swarm key: stamp outside the replay window"
    assert world.alive()
