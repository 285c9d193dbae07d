"""The robot node's parameters, one table (pure: no rclpy): its own, the pheromone table's, the behaviour's
(layers 0-4) and self-assembly's (layer 5). Each default is written once, here or in the dataclass a group is
made from; the node (nodes/robot.py), the launcher, the markers and the measurement, config/robot.yaml and
docs/parameters.md take them from here.
"""
from __future__ import annotations

from collabots_ros.behaviour.assembly import AssemblyParams
from collabots_ros.behaviour.controller import Controller
from collabots_ros.behaviour.paper import ASSEMBLY_PREFIX, SHARED_WITH_ASSEMBLY
from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.behaviour.plugin import DEFAULT
from collabots_ros.core.pheromone import PheromoneParams
from collabots_ros.param_spec import ParamSpec, dataclass_specs, read_only

# what `ros2 param set` changes on a running robot (validated in _on_set_parameters); the rest is read-only
RUNTIME_NODE_PARAMS = {"comm_range", "filter_margin", "max_robot_id", "position_limit"}
NODE_PARAMS: list[ParamSpec] = [
    ParamSpec("robot_id", 0, 0, 1023, "this robot's id; its namespace is /robot_<id>"),
    ParamSpec("controller", DEFAULT, None, None,
              "the controller plug-in: a name (paper, dispersion, aggregation, flocking, random_walk, majority, "
              "or an entry point of collabots_ros.controllers), module:Class or file.py:Class (docs/behaviours.md)"),
    ParamSpec("seed", 0, 0, 2**31 - 1, "seed of this robot's randomness (combined with robot_id)"),
    ParamSpec("comm_range", 1.5, 0.05, 100.0, "m; the robot hears only senders within this distance"),
    ParamSpec("filter_margin", 0.5, 0.01, 100.0,
              "m; the content-filter box is comm_range + margin and re-set after moving this far"),
    ParamSpec("content_filter", False, None, None,
              "DDS content filters on sender position (lossy past about six robots: docs/scaling.md); "
              "false: the sender position is read from each raw sample, then the distance check"),
    ParamSpec("poll_inputs", True, None, None,
              "take the swarm messages and the sensors (odometry, proximity, light, ground, cliff) at each control "
              "tick instead of waking the executor for each sample (docs/scaling.md); false: a callback per sample"),
    ParamSpec("qos_event_warnings", False, None, None,
              "rclpy's default QoS-event handlers (warnings on incompatible QoS or type) on this robot's topics; "
              "false: none, as each is an entity every executor pass visits (docs/scaling.md)"),
    ParamSpec("lockstep", True, None, None,
              "tick on the world's /world/step (lockstep: the same seed gives the same run whatever the load; "
              "docs/lockstep.md); false: free-running on sim-time timers (the world's lockstep must say the same)"),
    ParamSpec("lockstep_wait", 10.0, 0.1, 3600.0,
              "wall s a lockstep period waits for its sensor frame and its neighbours' messages before it goes "
              "on without them (counted and logged: the run is then no longer exact)"),
    ParamSpec("assembly", True, None, None,
              "run layer 5, self-assembly on terrain too hard alone (docs/assembly.md; false: no layer 5)"),
    ParamSpec("control_rate", 10.0, 0.5, 100.0, "Hz; controller ticks (sim time)"),
    ParamSpec("state_rate", 5.0, 0.1, 100.0, "Hz; RobotState on /swarm/pose"),
    ParamSpec("status_rate", 1.0, 0.1, 10.0, "Hz; RobotStatus counters on <ns>/status"),
    ParamSpec("max_robot_id", 1023, 0, 100000, "ids above this are rejected as unknown"),
    ParamSpec("position_limit", 1000.0, 1.0, 1e6, "m; positions beyond this are rejected as absurd"),
    ParamSpec("arena_width", 8.0, 0.5, 1000.0, "m; extent of the robot's topological map (x from 0)"),
    ParamSpec("arena_height", 8.0, 0.5, 1000.0, "m; extent of the robot's topological map (y from 0)"),
    ParamSpec("map_spacing", 0.5, 0.05, 100.0, "m; spacing of the places of the topological map"),
    ParamSpec("swarm_key_file", "", None, None,
              "file holding the swarm key: sign every swarm message, drop what does not verify (docs/security.md;"
              " empty: no authentication)"),
    ParamSpec("swarm_key_window", 5.0, 0.1, 3600.0,
              "sim s; with a swarm key, messages stamped further from the own clock are refused as replays"),
]
# the pheromone table's controls (PheromoneParams, paper's names), read-only: its state is quantised on them
PHEROMONE_PARAMS: list[ParamSpec] = read_only(dataclass_specs(
    PheromoneParams, note="pheromone (core/pheromone.py)"))
ROBOT_PARAMS: list[ParamSpec] = (read_only(NODE_PARAMS, {s.name for s in NODE_PARAMS} - RUNTIME_NODE_PARAMS)
                                 + PHEROMONE_PARAMS)

# layers 0-4: every BehaviourParams field, same name; runtime-settable but for what the controller copies
# at start-up. The body's radius and steering (robot_radius, max_omega, k_heading) feed layer 5 too
# (one body, one steering law): read-only, as layer 5 reads its parameters at start-up.
BEHAVIOUR: list[ParamSpec] = dataclass_specs(BehaviourParams, note="behaviour (docs/behaviour.md)")
# layer 5: AssemblyParams' own fields as assembly_<field> (travel_speed alone would read as any speed)
ASSEMBLY_PARAMS: list[ParamSpec] = read_only(dataclass_specs(
    AssemblyParams, note="self-assembly (docs/assembly.md)", prefix=ASSEMBLY_PREFIX, skip=SHARED_WITH_ASSEMBLY))
BEHAVIOUR_PARAMS: list[ParamSpec] = (read_only(BEHAVIOUR, set(Controller.FIXED_AT_START) | set(SHARED_WITH_ASSEMBLY))
                                     + ASSEMBLY_PARAMS)
BEHAVIOUR_NAMES = {s.name for s in BEHAVIOUR}
DEFAULTS: dict = {s.name: s.default for s in ROBOT_PARAMS + BEHAVIOUR_PARAMS}
