"""The paper's controller as a plug-in (the default, `controller:=paper`): layers 0-5 with the chirp relay
(controller.py), stigmergic navigation over the robot's pheromone table, the trail laid on reaching the
target, and layer 5 (self-assembly) with robot parameter assembly true. Its parameters are the robot's
behaviour and assembly_* parameters (docs/parameters.md), so it declares no Params of its own."""
from __future__ import annotations

from collabots_ros.behaviour.assembly import AssemblyParams, SelfAssembly
from collabots_ros.behaviour.controller import Controller
from collabots_ros.behaviour.narration import PhaseLog
from collabots_ros.behaviour.perception import Action, Perception
from collabots_ros.behaviour.plugin import Plugin, Robot
from collabots_ros.behaviour.layers.guided import Stigmergy
from collabots_ros.core.trail import Trail
from collabots_ros.trust.neighbourhood import Limits

SHARED_WITH_ASSEMBLY = ("robot_radius", "max_omega", "k_heading")  # one body, one steering law
ASSEMBLY_PREFIX = "assembly_"


class Paper(Plugin):
    metric = "ordering"

    def __init__(self, robot: Robot, assembly: SelfAssembly | None = None) -> None:
        """assembly: layer 5 given by the caller (the loop without ROS); by default it is made from the robot
        parameters (assembly, assembly_*)."""
        super().__init__(robot)
        from collabots_ros.node_params import dataclass_from
        c = robot.config
        if assembly is None and bool(c.get("assembly", False)):
            assembly = SelfAssembly(robot.robot_id, dataclass_from(AssemblyParams, c, ASSEMBLY_PREFIX,
                                                                   SHARED_WITH_ASSEMBLY), robot.arena)
        self.assembly = assembly
        pher = robot.pheromone
        # stigmergic navigation reads the same table the trail deposits on (behaviour/layers/guided.py)
        self.stigmergy = (Stigmergy(robot.body, pher.topomap, pher.table, robot.rng, float(c["map_spacing"]))
                          if "map_spacing" in c else None)
        self.controller = Controller(robot.robot_id, robot.body, robot.rng, assembly=assembly, arena=robot.arena,
                                     stigmergy=self.stigmergy)
        self.trail = Trail(pher.topomap, pher, max_len=Limits().max_path_len) if self.stigmergy else None
        self.phase_log = PhaseLog()
        if assembly is not None:
            robot.links.on_result = assembly.link_result

    def step(self, p: Perception) -> Action:
        robot, c = self.robot, self.controller
        action = c.step(p)
        for reason in c.relay.fresh_rejections:
            robot.reject(reason)  # implausible chirps count with the node's own rejections
        if line := self.phase_log.probe(c.memory, p.x, p.y, p.t):
            robot.log(line)
        if self.assembly is not None:
            if line := self.phase_log.assembly(self.assembly, p.x, p.y, p.t):
                robot.log(line)
            for other, attach in self.assembly.link_requests:
                robot.links.request(other, attach, self.assembly.hinged)
        if self.trail is not None:
            # a robot on the ring has reached the target area as much as one on the disc: both lay the trail
            self.trail.visit(p.x, p.y, action.state.on_target or c.memory.on_ring)
        return action

    def retune(self, body, params) -> None:
        if body is not None:
            self.controller.retune(body)

    def heard_deposit(self, deposit, path, relay_hops):
        return self.stigmergy.heard(deposit, path, relay_hops) if self.stigmergy is not None else None
