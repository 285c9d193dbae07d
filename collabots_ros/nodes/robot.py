"""The robot node: one robot's brain. It sees its own sensors and odometry and what neighbours within
comm_range told it, runs the subsumption controller, and drives its body through cmd_vel.

    ros2 run collabots_ros robot --ros-args -p robot_id:=3 -r __ns:=/robot_3 --params-file config/robot.yaml

The swarm topics are heard through a neighbour filter on the sender position (collabots_ros.nodes.filtered:
shared by the robot nodes of one process, or DDS content filters with content_filter true); every message
is then checked for exact distance and validity, and counted.

RobotNode is made of its parts, one concern each: its own sensors (robot_sensors), its swarm I/O
(robot_swarm), when it decides, free-running or in lockstep (robot_clock), and what it reports
(robot_status); the process that holds one or several robot nodes is robot_process's.
"""
from __future__ import annotations

import sys

import numpy as np
from collabots_msgs.srv import Link
from rcl_interfaces.msg import SetParametersResult
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter

from collabots_ros.behaviour.assembly import AssemblyParams
from collabots_ros.behaviour.controller import Controller
from collabots_ros.behaviour.paper import ASSEMBLY_PREFIX, SHARED_WITH_ASSEMBLY
from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.behaviour.plugin import (
    DEFAULT,
    Guarded,
    Pheromone,
    PluginError,
    Robot,
    load_plugin,
    params_from,
    plugin_name,
    specs_of,
)
from collabots_ros.core.pheromone import PheromoneParams, PheromoneTable
from collabots_ros.core.topomap import TopologicalMap
from collabots_ros.node_params import (
    ParameterError,
    ParamSpec,
    dataclass_from,
    dataclass_specs,
    declare_all,
    read_only,
    swarm_key_param,
)
from collabots_ros.nodes import robot_process
from collabots_ros.nodes.filtered import FanOut
from collabots_ros.nodes.guard import CallbackGuard
from collabots_ros.nodes.lockstep import LockstepDriver
from collabots_ros.nodes.robot_clock import RobotClock
from collabots_ros.nodes.robot_sensors import RobotSensors
from collabots_ros.nodes.robot_status import RobotReport
from collabots_ros.nodes.robot_swarm import RobotSwarm
from collabots_ros.nodes.shutdown import quiet_main
from collabots_ros.trust.neighbourhood import FilterBox, Limits, Neighbourhood
from collabots_ros.trust.plausibility import MapBounds
from collabots_ros.trust.swarm_key import KEYED_PARAMS_REFUSED, Freshness

# what `ros2 param set` changes on a running robot (validated in _on_set_parameters); the rest is read-only
RUNTIME_NODE_PARAMS = {"comm_range", "filter_margin", "max_robot_id", "position_limit"}
_NODE_PARAMS: list[ParamSpec] = [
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
ROBOT_PARAMS: list[ParamSpec] = (read_only(_NODE_PARAMS, {s.name for s in _NODE_PARAMS} - RUNTIME_NODE_PARAMS)
                                 + PHEROMONE_PARAMS)

# layers 0-4: every BehaviourParams field, same name; runtime-settable but for what the controller copies
# at start-up. The body's radius and steering (robot_radius, max_omega, k_heading) feed layer 5 too
# (one body, one steering law): read-only, as layer 5 reads its parameters at start-up.
_BEHAVIOUR: list[ParamSpec] = dataclass_specs(BehaviourParams, note="behaviour (docs/behaviour.md)")
# layer 5: AssemblyParams' own fields as assembly_<field> (travel_speed alone would read as any speed)
ASSEMBLY_PARAMS: list[ParamSpec] = read_only(dataclass_specs(
    AssemblyParams, note="self-assembly (docs/assembly.md)", prefix=ASSEMBLY_PREFIX, skip=SHARED_WITH_ASSEMBLY))
BEHAVIOUR_PARAMS: list[ParamSpec] = (read_only(_BEHAVIOUR, set(Controller.FIXED_AT_START) | set(SHARED_WITH_ASSEMBLY))
                                     + ASSEMBLY_PARAMS)
_BEHAVIOUR_NAMES = {s.name for s in _BEHAVIOUR}


class RobotNode(RobotSensors, RobotSwarm, RobotClock, RobotReport, Node):
    def __init__(self, fanout: FanOut | None = None, driver: LockstepDriver | None = None, **node_kwargs) -> None:
        """fanout: the swarm subscriptions shared by the robot nodes of this process (collabots_ros.nodes.
        filtered; None: this node's own). Content-filtered subscriptions (content_filter true) are per node.
        driver: lockstep, the process's LockstepDriver (None: this node's own)."""
        super().__init__("robot", parameter_overrides=[Parameter("use_sim_time", value=True)], **node_kwargs)
        p = declare_all(self, ROBOT_PARAMS + BEHAVIOUR_PARAMS)
        try:  # the controller plug-in, and its own parameters from its spec
            self.plugin_cls = load_plugin(p["controller"])
            p.update(declare_all(self, specs_of(self.plugin_cls)))
            plugin_params = params_from(self.plugin_cls, p)
        except PluginError as e:
            raise ParameterError(str(e)) from None
        self.values = p
        self.robot_id = int(p["robot_id"])
        self.lockstep = bool(p["lockstep"])
        if self.lockstep and (bool(p["content_filter"]) or not bool(p["poll_inputs"])):
            raise ParameterError("lockstep needs content_filter false and poll_inputs true (docs/lockstep.md)")
        self.lock_t: float | None = None  # lockstep: sim time of the period being computed
        self.sent = [0, 0, 0]  # RobotStates, Chirps, PheromoneDeposits published (lockstep's running totals)
        if self.lockstep:  # no /clock: the period's time comes with the world's Step
            self.set_parameters([Parameter("use_sim_time", value=False)])
        self.behaviour = dataclass_from(BehaviourParams, p)
        self.limits = Limits(max_robot_id=int(p["max_robot_id"]), position_limit=float(p["position_limit"]))
        self.use_filter = bool(p["content_filter"])
        # the swarm key (collabots_ros/trust/swarm_key.py): read from its file, never logged nor a parameter value
        self.swarm_key = swarm_key_param(p["swarm_key_file"])
        self.freshness = Freshness(float(p["swarm_key_window"]))
        self.box = FilterBox(float(p["comm_range"]), float(p["filter_margin"]))
        self.hood = Neighbourhood(self.robot_id, float(p["comm_range"]))
        # every callback below runs guarded: an exception drops its input, counts as a rejection, the robot goes on
        self.guard = CallbackGuard(self._log_error, self.hood.reject)
        g = self.guard.wrap
        # the discrete topological map, this robot's own pheromone table and its way to the target
        self.topomap = TopologicalMap.grid(0.0, 0.0, float(p["arena_width"]), float(p["arena_height"]),
                                           float(p["map_spacing"]))
        self.pheromone = PheromoneTable(dataclass_from(PheromoneParams, p), owner=str(self.robot_id))
        rng = np.random.default_rng([int(p["seed"]), self.robot_id])
        # the arena this robot knows (its map's extent): meeting points outside it are rejected, its own
        # are kept inside it
        arena = MapBounds(0.0, 0.0, float(p["arena_width"]), float(p["arena_height"]))
        # the plug-in sees its Robot only (behaviour/plugin.py): link requests go to the world's /world/link
        # service, answers come back through robot.links; deposits it lays are sent from here
        self.robot = Robot(self.robot_id, plugin_params, self.behaviour, rng, Pheromone(self.pheromone, self.topomap),
                           arena=arena, config=dict(p), log=self.get_logger().info)
        try:
            self.plugin = self.plugin_cls(self.robot)
        except Exception as e:  # noqa: BLE001 - the user's constructor
            raise ParameterError(f"controller {plugin_name(self.plugin_cls)} on robot {self.robot_id}: construction "
                                 f"failed: {type(e).__name__}: {e}") from None
        self.guarded = Guarded(self.plugin, str(p["controller"]), self.robot_id, self.behaviour)
        # the paper's controller's parts, for its counters (None for another plug-in)
        self.controller: Controller | None = getattr(self.plugin, "controller", None)
        self.assembly = getattr(self.plugin, "assembly", None)
        self.stigmergy = getattr(self.plugin, "stigmergy", None)
        self.link_client = self.create_client(Link, "/world/link")
        self._link_pending: set[tuple[int, bool]] = set()
        expected_ns = f"/robot_{self.robot_id}"
        if self.get_namespace() != expected_ns:
            self.get_logger().warning(f"namespace is {self.get_namespace()!r}; the world drives robot "
                                      f"{self.robot_id} on {expected_ns}")
        warn = bool(p["qos_event_warnings"])
        sub_events = None if warn else SubscriptionEventCallbacks(use_default_callbacks=False)
        pub_events = None if warn else PublisherEventCallbacks(use_default_callbacks=False)
        poll = bool(p["poll_inputs"])  # poll_inputs: sensors and swarm messages taken at each control tick
        self._open_sensors(poll, sub_events)
        self._open_swarm(fanout, poll, sub_events, pub_events)
        self._start_clock(p, driver)
        self.add_on_set_parameters_callback(
            g(self._on_set_parameters, default=SetParametersResult(successful=False, reason="internal error")))
        self.get_logger().info(f"robot {self.robot_id} up: comm_range {self.box.comm_range} m, "
                               f"content filter {'on' if self.use_filter else 'off'}, "
                               f"swarm key {'on' if self.swarm_key else 'off'}")

    # --- parameters set at run time (read-only ones never get here: rclpy refuses them) ------------
    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        if self.swarm_key is not None:  # anyone on the domain can call the parameter services: not a key holder
            return SetParametersResult(successful=False, reason=KEYED_PARAMS_REFUSED)
        new = {q.name: q.value for q in params if q.name in self.values}
        v = {**self.values, **new}
        try:
            FilterBox(float(v["comm_range"]), float(v["filter_margin"]))  # validates
            limits = Limits(max_robot_id=int(v["max_robot_id"]), position_limit=float(v["position_limit"]))
            behaviour = dataclass_from(BehaviourParams, v) if _BEHAVIOUR_NAMES & set(new) else None
            own = {s.name for s in specs_of(self.plugin_cls)}
            plugin_params = params_from(self.plugin_cls, v) if own & set(new) else None
        except ValueError as e:
            return SetParametersResult(successful=False, reason=str(e))
        if behaviour is not None or plugin_params is not None:
            self.plugin.retune(behaviour, plugin_params)
        if {"comm_range", "filter_margin"} & set(new):
            self.box.resize(float(v["comm_range"]), float(v["filter_margin"]))  # re-subscribes on the next odom
            self.hood.comm_range = float(v["comm_range"])
        self.limits = limits
        self.values = v
        if new:
            self.get_logger().info("set " + ", ".join(f"{k} {val}" for k, val in sorted(new.items())))
        return SetParametersResult(successful=True)


def main(args: list[str] | None = None) -> int:
    return quiet_main(lambda argv: robot_process.run(argv, RobotNode), args)


if __name__ == "__main__":
    sys.exit(main())
