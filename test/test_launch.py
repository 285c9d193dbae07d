"""`ros2 launch collabots_ros swarm.launch.py`: the launch file, found through the ament index, starts the
world and the robots (needs launch and launch_ros, which a full ROS 2 install has)."""
import sys

import pytest
from ros_probe import probe_node

LAUNCH_MISSING = ("launch and launch_ros are not importable here (they are not on this machine's package "
                  "index); a full ROS 2 install has them")


def test_launch_file_starts_world_and_robots(ros_env, procs):
    pytest.importorskip("launch", reason=LAUNCH_MISSING)
    pytest.importorskip("launch_ros", reason=LAUNCH_MISSING)
    env = dict(ros_env, AMENT_PREFIX_PATH=":".join(filter(None, [sys.prefix, ros_env.get("AMENT_PREFIX_PATH")])))
    # what `ros2 launch PKG FILE args` does: the file from <share>/launch of the indexed package
    code = ("import sys\n"
            "from pathlib import Path\n"
            "from ament_index_python.packages import get_package_share_directory\n"
            "from launch import LaunchDescription, LaunchService\n"
            "from launch.actions import IncludeLaunchDescription\n"
            "from launch.launch_description_sources import PythonLaunchDescriptionSource\n"
            "f = Path(get_package_share_directory('collabots_ros')) / 'launch' / 'swarm.launch.py'\n"
            "ls = LaunchService(argv=sys.argv[1:])\n"
            "ls.include_launch_description(LaunchDescription([IncludeLaunchDescription(\n"
            "    PythonLaunchDescriptionSource(str(f)),\n"
            "    launch_arguments={'robots': '2', 'scenario': 'small', 'real_time_factor': '0'}.items())]))\n"
            "sys.exit(ls.run())\n")
    procs.start("launch", [sys.executable, "-c", code], env=env)
    want = {("world", "/"), ("robot", "/robot_0"), ("robot", "/robot_1")}
    with probe_node(ros_env) as node:
        ok = node.spin_until(lambda: want <= set(node.get_node_names_and_namespaces()), 60)
        assert ok, node.get_node_names_and_namespaces()

