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

from collabots_ros.behaviour.controller import Controller
from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.behaviour.plugin import (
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
    dataclass_from,
    declare_all,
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
from collabots_ros.specs.robot import BEHAVIOUR_NAMES, BEHAVIOUR_PARAMS, ROBOT_PARAMS
from collabots_ros.trust.neighbourhood import FilterBox, Limits, Neighbourhood
from collabots_ros.trust.plausibility import MapBounds
from collabots_ros.trust.swarm_key import KEYED_PARAMS_REFUSED, Freshness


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
        self.guard = CallbackGuard(self._log_error, self.hood.reject, running=self.context.ok)
        g = self.guard.wrap
        # the discrete topological map (read-only, shared by the nodes of a process), this robot's own
        # pheromone table and its way to the target
        self.topomap = TopologicalMap.shared_grid(0.0, 0.0, float(p["arena_width"]), float(p["arena_height"]),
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
            behaviour = dataclass_from(BehaviourParams, v) if BEHAVIOUR_NAMES & set(new) else None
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
