"""The one simulation loop without ROS, on ARGoS' pattern: pre-step, controller step, post-step.

Per control tick:
1. pre-step: the physics backend reads every robot's own sensors into a Perception (odometry, rays,
   light, ground, cliff); the communication medium adds what each robot heard: the RobotState
   equivalents (behaviour.perception.Neighbour) and chirps sent last tick by robots within comm_range;
2. controller step: each robot's Controller turns its Perception into an Action;
3. post-step: the Action's (v, omega) goes to the backend's actuators, layer 5's link requests to the
   backend's link actuator (its answer back to layer 5), Action.state and chirps into the medium for
   the next tick, and the backend advances its physics by one control period.

A controller sees only its sensors and what it heard, never ground truth: ground truth is read here
only for the medium's range check. The robot and world nodes do the same over ROS (one tick of
latency there is the topic delivery); docs/simulation.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from collabots_ros.behaviour.controller import Controller
from collabots_ros.behaviour.perception import (
    Action,
    ChirpHeard,
    ChirpOut,
    Neighbour,
    Perception,
)
from collabots_ros.sim import SimError

__all__ = ["Medium", "Physics", "SimLoop"]


class Physics(Protocol):
    """A physics backend: bodies, their sensors and actuators (sim.kinematic, sim.assembly_harness)."""

    @property
    def t(self) -> float:
        """Sim time (s)."""

    def robot_ids(self) -> list[int]:
        """Robots present, in a fixed order."""

    def sense(self, ids: list[int]) -> list[Perception]:
        """Each robot's own sensor readings (neighbours and chirps left empty: the medium fills them)."""

    def where(self, ids: list[int]) -> dict[int, tuple[float, float]]:
        """True (x, y) of each robot: for the medium's range check only."""

    def actuate(self, robot_id: int, v: float, omega: float) -> None:
        """The wheel command until the next tick."""

    def link(self, a: int, b: int, attach: bool, hinge: bool = False) -> bool:
        """Attach (or detach) a physical link between robots a and b (hinged: a drawbar free in pitch, else
        rigid); False when refused."""

    def advance(self) -> None:
        """Physics for one control period."""


@dataclass
class _Sent:
    state: Neighbour
    chirps: list[ChirpOut]


class Medium:
    """The radio: what a robot sends in one tick reaches the robots within comm_range in the next."""

    def __init__(self, comm_range: float) -> None:
        if not comm_range > 0:
            raise SimError(f"comm_range: must be > 0 (got {comm_range!r})")
        self.comm_range = float(comm_range)
        self._sent: dict[int, _Sent] = {}  # sender -> what it sent last tick
        self._heard: dict[int, dict[int, Neighbour]] = {}  # receiver -> latest RobotState per sender

    def deliver(self, ids: list[int], where: dict[int, tuple[float, float]]
                ) -> dict[int, tuple[dict[int, Neighbour], list[ChirpHeard]]]:
        """For each receiver: every RobotState heard so far (latest per sender; the controller ages them
        out by their stamp) and the chirps sent last tick, by senders in range now."""
        out: dict[int, tuple[dict[int, Neighbour], list[ChirpHeard]]] = {}
        for rid in ids:
            heard = self._heard.setdefault(rid, {})
            chirps: list[ChirpHeard] = []
            for s, sent in self._sent.items():
                if s == rid or s not in where or math.dist(where[s], where[rid]) > self.comm_range:
                    continue
                heard[s] = sent.state
                st = sent.state
                chirps.extend(ChirpHeard(sender=s, origin=c.origin, kind=c.kind, x=st.x, y=st.y,
                                         target_x=c.target_x, target_y=c.target_y, target_radius=c.target_radius,
                                         strength=c.strength, hops=c.hops, seq=c.seq, stamp=st.stamp)
                              for c in sent.chirps)
            out[rid] = (dict(heard), chirps)
        self._sent = {}
        return out

    def send(self, p: Perception, robot_id: int, action: Action) -> None:
        """Queue this tick's RobotState (own odometry + Action.state) and chirps for the next tick."""
        s = action.state
        state = Neighbour(robot_id=robot_id, x=p.x, y=p.y, vx=p.vx, vy=p.vy, layer=int(action.layer), stamp=p.t,
                          fitness=s.fitness, best_x=s.best_x, best_y=s.best_y, on_target=s.on_target,
                          perimeter_angle=s.perimeter_angle, target_x=s.target_x, target_y=s.target_y,
                          links=tuple(s.links), heading_vote=s.heading_vote)
        self._sent[robot_id] = _Sent(state, list(action.chirps))

    def forget(self, robot_id: int) -> None:
        """A robot left the world: it sends nothing more (what others heard from it ages out)."""
        self._sent.pop(robot_id, None)
        self._heard.pop(robot_id, None)


class SimLoop:
    """Steps a backend's robots, each with its own Controller (or a plug-in, sim/plugins.PluginRobot), through
    the medium."""

    def __init__(self, physics: Physics, controllers: dict[int, Controller], comm_range: float) -> None:
        self.physics = physics
        self.controllers = controllers
        self.medium = Medium(comm_range)
        self.actions: dict[int, Action] = {}
        self.ticks = 0

    def step(self) -> None:
        ph = self.physics
        ids = [rid for rid in ph.robot_ids() if rid in self.controllers]
        # pre-step: own sensors, then what the radio brought
        percepts = ph.sense(ids)
        heard = self.medium.deliver(ids, ph.where(ids))
        for rid, p in zip(ids, percepts):
            p.neighbours, p.chirps = heard[rid]
        # controller step and post-step actuation
        for rid, p in zip(ids, percepts):
            c = self.controllers[rid]
            a = c.step(p)
            self.actions[rid] = a
            ph.actuate(rid, a.v, a.omega)
            self._links(c)
            self.medium.send(p, rid, a)
        ph.advance()
        self.ticks += 1

    def _links(self, c: Controller) -> None:
        """Layer 5's link requests are an actuator: the backend answers each, the answer goes back."""
        links = getattr(c, "links", None)
        if links is not None:  # a plug-in's (behaviour/plugin.py Links; sim/plugins.py)
            for other, attach, hinge in links.take():
                links.result(other, attach, self.physics.link(c.robot_id, other, attach, hinge))
            return
        top = c.assembly
        for other, attach in getattr(top, "link_requests", ()):
            hinge = bool(getattr(top, "hinged", False))
            top.link_result(other, attach, self.physics.link(c.robot_id, int(other), bool(attach), hinge))

    def remove(self, robot_id: int) -> None:
        """The robot's controller stops (its node died); the backend removes the body."""
        self.controllers.pop(robot_id, None)
        self.actions.pop(robot_id, None)
        self.medium.forget(robot_id)
