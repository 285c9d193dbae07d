"""The launcher's values and the measurement's, one table (pure: no rclpy): the defaults of `swarm`'s options
(collabots_ros/launcher/config.RunConfig and the command line take them from here; the launch file takes them
from the command line) and of the measurement it hosts. What the launcher hands on to a node as that node's
parameter has the node's default (specs/world.py, specs/robot.py), not a second one: the run's speed,
--real-time-factor, is the world's real_time_factor; the measurement's comm range is the robots'.
"""
from __future__ import annotations

from collabots_ros.param_spec import ParamSpec
from collabots_ros.specs.world import NODE_DEFAULTS as WORLD

LAUNCHER_PARAMS: list[ParamSpec] = [
    ParamSpec("scenario", WORLD["scenario"], None, None, "scenario name or YAML path (the world's scenario)"),
    ParamSpec("robots", WORLD["robot_count"], 0, 1024, "robot count; 0 = the scenario's (the world's robot_count)"),
    ParamSpec("duration", 150.0, 0.0, 1e7, "sim s to run at most"),
    ParamSpec("demo_duration", 120.0, 0.0, 1e7, "sim s to run at most with --demo"),
    ParamSpec("real_time_factor", WORLD["real_time_factor"], 0.0, 1000.0,
              "the run's speed: the world's real_time_factor, sim s per wall s at most; 0 = as fast as the machine "
              "allows (in lockstep the run is the same at any speed)"),
    ParamSpec("seed", 1, 0, 2**31 - 1, "seed of the robots and the sensor noise"),
    ParamSpec("physics", WORLD["physics"], None, None, "the world's physics backend: pybullet or kinematic"),
    ParamSpec("nodes_per_process", 0, 0, 1024, "robot nodes sharing a process; 0 = chosen from the robot count"),
    ParamSpec("stagger", 0.15, 0.0, 1e6, "wall s between robot starts"),
    ParamSpec("until_reached", 0, 0, 1024, "stop once this many robots reached the target area; 0 = off"),
    ParamSpec("target_ordering", 0.8, 0.0, 1.0, "ordering factor that counts as 'perimeter formed'"),
    ParamSpec("hold", 3.0, 0.0, 1e6, "sim s the target ordering must hold"),
    ParamSpec("out", "out/swarm", None, None, "directory for logs, series, plots, result.json"),
    ParamSpec("progress", 5.0, 0.0, 1e6, "sim s between progress lines"),
    ParamSpec("wedged_after", 5.0, 0.0, 1e6, "sim s without a RobotState after which a live robot is wedged"),
    ParamSpec("lockstep_timeout", 30.0, 1.0, 3600.0,
              "wall s the world waits for a live robot's answer (the launcher's value for the world's "
              "lockstep_timeout: a run it starts ends sooner than a world started by hand)"),
    ParamSpec("world_timeout", 20.0, 0.0, 1e6, "--robots-only, --measure-only: wall s without the world's clock"),
    ParamSpec("ring_tolerance", 0.1, 0.0, 1e6, "measurement: m of radial error a robot on the ring may have"),
    ParamSpec("angle_tolerance", 0.5, 0.0, 1.0,
              "measurement: angular error a robot on the ring may have, as a fraction of the spacing 2 pi / N"),
]
DEFAULTS: dict = {s.name: s.default for s in LAUNCHER_PARAMS}
