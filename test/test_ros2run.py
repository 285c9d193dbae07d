"""`ros2 run collabots_ros robot` finds our executable the way ros2run does, and it runs as asked."""
import os
import sys
from pathlib import Path

from rcl_interfaces.srv import GetParameters

from ros_probe import probe_node


def ros2run_lookup(package: str, executable: str) -> Path:
    """ros2run's lookup: the package prefix from the ament index, then <prefix>/lib/<pkg>/<exe>."""
    from ament_index_python.packages import get_package_prefix
    prefix = Path(get_package_prefix(package))
    exe = prefix / "lib" / package / executable
    assert exe.is_file() and os.access(exe, os.X_OK), exe
    return exe


def test_lookup_lists_every_executable(monkeypatch):
    monkeypatch.setenv("AMENT_PREFIX_PATH", sys.prefix)
    from ament_index_python.packages import get_packages_with_prefixes
    assert get_packages_with_prefixes()["collabots_ros"] == sys.prefix
    assert "collabots_msgs" in get_packages_with_prefixes()
    for exe in ("robot", "world", "swarm", "record", "replay", "collabots"):
        ros2run_lookup("collabots_ros", exe)


def test_found_robot_runs_with_name_namespace_and_parameter(ros_env, procs, monkeypatch):
    monkeypatch.setenv("AMENT_PREFIX_PATH", sys.prefix)
    exe = ros2run_lookup("collabots_ros", "robot")
    procs.start("robot_7", [str(exe), "--ros-args", "-p", "robot_id:=7", "-r", "__ns:=/robot_7"], env=ros_env)
    with probe_node(ros_env) as node:
        seen = node.spin_until(lambda: ("robot", "/robot_7") in node.get_node_names_and_namespaces(), 30)
        assert seen, node.get_node_names_and_namespaces()
        client = node.create_client(GetParameters, "/robot_7/robot/get_parameters")
        assert node.spin_until(client.service_is_ready, 15)
        fut = client.call_async(GetParameters.Request(names=["robot_id", "lockstep"]))
        assert node.spin_until(fut.done, 10)
        values = fut.result().values
        assert values[0].integer_value == 7
        assert values[1].bool_value is True  # the default: it ticks on the world's /world/step
