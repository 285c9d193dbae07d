"""`ros2 launch collabots_ros swarm.launch.py robots:=12 scenario:=default` (needs launch_ros, i.e. a full
ROS 2 install; the pip-wheel setup here has no launch, so `swarm` is the launcher used by the demo).

The same layout as `swarm`: one world node, one process per robot in /robot_<id>, params from config/ of the
package's share directory, found through the ament index (the set-up links config/ and launch/ there, a colcon
or pip install copies them).
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _nodes(context):
    share = get_package_share_directory("collabots_ros")
    robots = int(LaunchConfiguration("robots").perform(context))
    scenario = LaunchConfiguration("scenario").perform(context)
    seed = int(LaunchConfiguration("seed").perform(context))
    rtf = float(LaunchConfiguration("real_time_factor").perform(context))
    if not os.path.isfile(scenario):
        scenario = os.path.join(share, "config", "scenarios", f"{scenario}.yaml")
    world = Node(package="collabots_ros", executable="world", name="world", output="screen",
                 parameters=[os.path.join(share, "config", "world.yaml"),
                             {"scenario": scenario, "robot_count": robots, "seed": seed,
                              "real_time_factor": rtf, "wait_for_robots": 30.0 + robots}])
    nodes = [world]
    for i in range(robots):
        nodes.append(Node(package="collabots_ros", executable="robot", name="robot", namespace=f"robot_{i}",
                          output="log",
                          parameters=[os.path.join(share, "config", "robot.yaml"),
                                      {"robot_id": i, "seed": seed}]))
    return nodes


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("robots", default_value="12"),
        DeclareLaunchArgument("scenario", default_value="default"),
        DeclareLaunchArgument("seed", default_value="1"),
        DeclareLaunchArgument("real_time_factor", default_value="1.0"),
        OpaqueFunction(function=_nodes),
    ])
