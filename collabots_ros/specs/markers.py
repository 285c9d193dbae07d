"""The markers node's parameters, one table (pure: no rclpy). What it draws as the robots have it (comm range,
body radius, ring margin, map spacing, the swarm key's window) defaults to the robot's own value
(specs/robot.py), so each default is written once; the node (nodes/markers.py) and config/markers.yaml take
them from here.
"""
from __future__ import annotations

from collabots_ros.param_spec import ParamSpec
from collabots_ros.specs.robot import DEFAULTS as ROBOT

MARKERS_PARAMS: list[ParamSpec] = [
    ParamSpec("scenario", "default", None, None, "scenario name (config/scenarios/<name>.yaml) or a path"),
    ParamSpec("rate", 5.0, 0.1, 60.0, "Hz (sim); robots, links and chirps are redrawn at most this often"),
    ParamSpec("static_period", 2.0, 0.1, 3600.0, "s (sim); arena, obstacles, zones, target, ring republished"),
    ParamSpec("pheromone_period", 1.0, 0.1, 3600.0, "s (sim); the pheromone line list republished"),
    ParamSpec("robot_radius", ROBOT["robot_radius"], 0.01, 1.0, "m; body radius drawn (and for the derived ring)"),
    ParamSpec("perimeter_radius", -1.0, -1.0, 1000.0,
              "m; desired ring radius; -1 = target radius + robot_radius + ring_margin (as the robots)"),
    ParamSpec("ring_margin", ROBOT["ring_margin"], 0.0, 10.0, "m; ring beyond the target's edge and a body radius"),
    ParamSpec("comm_range", ROBOT["comm_range"], 0.01, 100.0, "m; radius of the comm-range circles"),
    ParamSpec("show_comm_range", False, None, None, "draw each robot's comm-range circle"),
    ParamSpec("chirp_lifetime", 1.0, 0.1, 60.0, "s (sim); a chirp relay line stays this long"),
    ParamSpec("map_spacing", ROBOT["map_spacing"], 0.05, 10.0, "m; the topological map's spacing (as the robots')"),
    ParamSpec("evaporation_period", ROBOT["evaporation_period"], 0.05, 3600.0,
              "s (sim); one pheromone evaporation iteration (as the robots')"),
    ParamSpec("pheromone_threshold", 0.02, 0.0, 1.0, "tau / tau_max below which an edge is not drawn"),
    ParamSpec("swarm_key_file", "", None, None,
              "the robots' swarm key file (docs/security.md): draw only what verifies; empty: draw what is heard"),
    ParamSpec("swarm_key_window", ROBOT["swarm_key_window"], 0.1, 3600.0,
              "s (sim); with the key, messages stamped further away are not drawn"),
]
