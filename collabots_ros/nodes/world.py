"""The world node: pybullet physics and the robots' sensors. It takes no decision for any robot.

    ros2 run collabots_ros world --ros-args -p scenario:=default -p real_time_factor:=1.0

Publishes /clock (sim time), per robot /robot_<id>/{odom, proximity, light, ground, cliff}, /world/status and
/world/ground_truth (for the measurement component only); drives each body from /robot_<id>/cmd_vel;
serves /world/link (collabots_msgs/srv/Link) for self-assembly links between touching bodies.

WorldNode is made of its parts: the free-running robots' topics and loop (world_robots), lockstep's barrier and
loop (world_lockstep), the links (world_links) and the clocks (world_pace); the process is world_process's.
"""
from __future__ import annotations

import dataclasses
import sys
import threading

import numpy as np
from collabots_msgs.msg import SwarmGroundTruth, WorldStatus
from collabots_msgs.srv import Link
from rcl_interfaces.msg import SetParametersResult
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from collabots_ros.config_paths import find_scenario
from collabots_ros.node_params import (
    ParameterError,
    declare_all,
    swarm_key_param,
)
from collabots_ros.nodes import world_process
from collabots_ros.nodes import world_convert
from collabots_ros.nodes.guard import CallbackGuard
from collabots_ros.nodes.shutdown import quiet_main
from collabots_ros.nodes.world_links import WorldLinks
from collabots_ros.nodes.world_lockstep import WorldLockstep
from collabots_ros.nodes.world_pace import Every
from collabots_ros.nodes.world_robots import WorldRobots
from collabots_ros.sim import SimError
from collabots_ros.sim.backends import make_world
from collabots_ros.sim.physics import WorldParams
from collabots_ros.sim.scenario import load_scenario
from collabots_ros.specs.world import PHYSICS_PARAMS, WORLD_NODE_PARAMS
from collabots_ros.trust.swarm_key import KEYED_PARAMS_REFUSED


CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)


class WorldNode(WorldRobots, WorldLockstep, WorldLinks, Node):
    def __init__(self) -> None:
        super().__init__("world")
        p = declare_all(self, WORLD_NODE_PARAMS + PHYSICS_PARAMS)
        self.p = p
        # a keyed swarm: the parameter services are open to anyone on the domain, so they change nothing
        self.swarm_key = swarm_key_param(p["swarm_key_file"])
        self.refused_by_key: dict[str, int] = {}  # StepCommands and link requests that failed the swarm key
        self.link_stamps: dict[int, float] = {}  # with the key: the newest link request accepted per robot
        try:
            scenario = load_scenario(find_scenario(p["scenario"]))
            scenario = scenario.with_robots(int(p["robot_count"]))
            wp = WorldParams(**{f.name: p[f.name] for f in dataclasses.fields(WorldParams)})
            self.world = make_world(str(p["physics"]), scenario, wp, gui=bool(p["gui"]))
        except (SimError, FileNotFoundError, ValueError) as e:
            raise ParameterError(str(e)) from None
        self.scenario = scenario
        self.ids = self.world.spawn_robots()
        self.rng = np.random.default_rng(int(p["seed"]))
        self.lock = threading.Lock()
        self.commands: dict[int, tuple[float, float]] = {}  # written by the spinner, taken by run(): self.lock
        self.rtf_target = float(p["real_time_factor"])  # settable at run time

        # a command or link request that makes a callback fail is dropped and counted; the world goes on
        self.guard = CallbackGuard(lambda text: self.get_logger().error(text) if self.context.ok() else None,
                                   running=self.context.ok)
        g = self.guard.wrap
        self.lockstep = bool(p["lockstep"])
        self.clock_pub = self.create_publisher(Clock, "/clock", CLOCK_QOS)
        self.status_pub = self.create_publisher(WorldStatus, "/world/status", 10)
        self.truth_pub = self.create_publisher(SwarmGroundTruth, "/world/ground_truth", 10)
        self.pubs: dict[int, tuple] = {}
        self.frame_pubs: dict[int, object] = {}  # lockstep: one SensorFrame per robot and period
        # the per-robot publishers without QoS event handlers: each handler is a waitable the executor visits on
        # every wake, and at 200 robots their Python bookkeeping held the answers of a period for seconds
        quiet = PublisherEventCallbacks(use_default_callbacks=False)
        for rid in self.ids:
            if self.lockstep:
                self._open_robot_frames(rid, quiet)
            else:
                self._open_robot(rid, quiet)
        if self.lockstep:
            self._open_lockstep()
        self.create_service(Link, "/world/link", g(self._on_link, default=Link.Response(success=False,
                                                                                    message="request failed")))
        self.sched = {k: Every(p[f"{k}_rate"]) for k in ("odom", "proximity", "light", "ground",
                                                          "ground_truth", "status")}
        # every robot process handles each /clock message in Python: send no more than its timers need
        self.clock_due = Every(p["clock_rate"])
        self.rejected_cmds = 0
        self.add_on_set_parameters_callback(
            g(self._on_set_parameters, default=SetParametersResult(successful=False, reason="internal error")))
        self.get_logger().info(
            f"world up: scenario {scenario.name} ({scenario.source}), {len(self.ids)} robots, "
            f"physics {p['physics']}, time step {wp.time_step:.4f} s, real_time_factor {p['real_time_factor']}")

    # --- inputs ----------------------------------------------------------------------------------
    def _on_set_parameters(self, params: list) -> SetParametersResult:
        """Only real_time_factor gets here (the rest is read-only; rclpy checked its range)."""
        if self.swarm_key is not None:
            return SetParametersResult(successful=False, reason=KEYED_PARAMS_REFUSED)
        for q in params:
            if q.name == "real_time_factor":
                self.rtf_target = float(q.value)  # run() re-anchors its pacing on the change
                self.get_logger().info(f"real_time_factor set to {self.rtf_target}")
        return SetParametersResult(successful=True)

    # --- outputs ---------------------------------------------------------------------------------
    def publish_status(self, t: float, wall: float, rtf: float, active: int) -> None:
        self.status_pub.publish(world_convert.world_status(t, wall, rtf, self.rtf_target, len(self.ids), active,
                                                     sorted(self.world.links())))

    # --- the loop --------------------------------------------------------------------------------
    def run(self) -> None:
        if self.lockstep:
            self.run_lockstep()
        else:
            self.run_free()

    def _update_gates(self, t: float) -> None:
        for gate in self.world.gates:  # the scenario's mid-run closings (sim/terrain.py, Gate)
            if gate.update(t):
                self.get_logger().info(f"sim {t:.1f} s: a passage closes (scenario event at {gate.at:g} s)")


def main(args: list[str] | None = None) -> int:
    return quiet_main(lambda argv: world_process.run(argv, WorldNode), args)


if __name__ == "__main__":
    sys.exit(main())
