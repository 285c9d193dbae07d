"""`ros2 launch collabots_ros swarm.launch.py robots:=12 scenario:=default` (needs launch and launch_ros, i.e. a
full ROS 2 install; the pip-wheel set-up here has no launch, so `swarm` is the launcher the demo uses).

The same run as `swarm` with the same options (`ros2 launch collabots_ros swarm.launch.py --show-args`; names
with underscores, defaults from swarm's own parser): the world, the markers node, one process per robot (or
`nodes_per_process` robots) in /robot_<id>, a recorder with `record:=FILE`, and `swarm --measure-only`, the
measurement that is the world's observer in lockstep and writes result.json, series.csv and the plots to
`out`. Every process gets the UDP-only DDS profile on 127.0.0.1 (`udp_only:=false`: the caller's DDS
environment) and the domain `domain_id` (empty: a free one, leased as `swarm` leases it). The launch ends
when the measurement does. The plan itself is collabots_ros/launch_plan.py.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, ExecuteProcess, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration

from collabots_ros.launch_plan import launch_arguments, plan
from collabots_ros.processes import DomainLease

_LEASES = []  # held for the launch's lifetime: no other collabots run takes the domain meanwhile


def _processes(context):
    values = {a.name: LaunchConfiguration(a.name).perform(context) for a in launch_arguments()}
    if values["domain_id"]:
        domain = int(values["domain_id"])
    else:
        lease = DomainLease().__enter__()
        _LEASES.append(lease)
        domain = lease.domain_id
    actions = []
    for p in plan(values, domain):
        actions.append(ExecuteProcess(cmd=p.cmd, name=p.name, env=p.env,
                                      output="screen" if p.name == "measure" else "log"))
    measure = actions[-1]
    actions.append(RegisterEventHandler(OnProcessExit(target_action=measure,
                                                      on_exit=[EmitEvent(event=Shutdown(reason="run ended"))])))
    return actions


def generate_launch_description():
    return LaunchDescription([DeclareLaunchArgument(a.name, default_value=a.default, description=a.description)
                              for a in launch_arguments()] + [OpaqueFunction(function=_processes)])
