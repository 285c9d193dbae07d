"""What a robot's controller sees (Perception) and what it answers (Action).

These are the only data crossing the controller's boundary: the robot node fills a Perception
from its own sensors, odometry and the messages it heard, and publishes the returned Action.
The controller never sees ground truth (the ARGoS rule).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np


class ChirpKind(IntEnum):
    """What a chirp asks for."""

    COME_HITHER = 0  # "come hither": congregate at the reported target
    TARGET_FOUND = 1  # treated like COME_HITHER on reception (same content)
    ASSEMBLE = 2  # the self-assembly layer's (5) call to a meeting point: a rigid chain (a beam over a gap)
    ASSEMBLE_HINGED = 3  # the same for a hinged chain (up a ramp)


ASSEMBLE_KINDS = (ChirpKind.ASSEMBLE, ChirpKind.ASSEMBLE_HINGED)


class Layer(IntEnum):
    """Subsumption layers; a higher number suppresses every lower one."""

    AVOID = 0
    WANDER = 1
    GUIDED = 2
    CONGREGATE = 3
    PERIMETER = 4
    ASSEMBLY = 5


@dataclass(frozen=True)
class Neighbour:
    """The latest RobotState heard from one robot within communication range."""

    robot_id: int
    x: float  # m, world frame, as the sender's own odometry has it
    y: float
    vx: float = 0.0  # m/s
    vy: float = 0.0
    layer: int = 0  # the layer that drove it (Layer)
    stamp: float = 0.0  # sim time (s) when heard
    fitness: float = math.nan
    best_x: float = math.nan
    best_y: float = math.nan
    on_target: bool = False
    perimeter_angle: float = math.nan  # nan if not on the ring
    target_x: float = math.nan
    target_y: float = math.nan
    links: tuple[int, ...] = ()  # self-assembly: ids it is physically linked to
    heading_vote: float = math.nan  # self-assembly: its proposed collective heading (nan: not a chain member)


@dataclass
class ChirpHeard:
    """One chirp received since the last control tick."""

    sender: int
    origin: int  # robot that first chirped
    kind: int
    x: float  # sender position
    y: float
    target_x: float  # m, the called place (a target disc's centre, or an ASSEMBLE meeting point)
    target_y: float
    target_radius: float  # m
    strength: float  # as heard: 1 at the origin, decayed by every relay
    hops: int  # relays between the origin and this sender
    seq: int  # the origin's call number: (origin, seq) names one call
    stamp: float  # sim time (s) when heard


@dataclass
class ChirpOut:
    """A chirp to publish this tick (original or relay)."""

    kind: int
    origin: int
    target_x: float
    target_y: float
    target_radius: float
    strength: float
    hops: int
    seq: int


@dataclass
class Perception:
    """Everything one robot knows at a control tick (own odometry is world frame and noisy)."""

    t: float
    x: float
    y: float
    yaw: float
    vx: float = 0.0
    vy: float = 0.0
    omega: float = 0.0
    ranges: np.ndarray = field(default_factory=lambda: np.zeros(0))  # from the robot centre
    ray_angles: np.ndarray = field(default_factory=lambda: np.zeros(0))  # robot frame, rad
    range_max: float = 1.0
    light: float = 0.0
    on_target: bool = False
    cliff: float = math.nan  # m of drop read by the cliff sensor ahead (0 = floor; nan = no cliff sensor)
    neighbours: dict[int, Neighbour] = field(default_factory=dict)
    chirps: list[ChirpHeard] = field(default_factory=list)


@dataclass
class Advertised:
    """What a robot tells its neighbours beside its pose: the RobotState fields the controller decides
    (named as in Neighbour, which is how a receiver sees them)."""

    on_target: bool = False  # on the target area (a prober claims it even while briefly off it)
    fitness: float = math.nan  # PSO personal-best fitness (light)
    best_x: float = math.nan  # where that best was sampled
    best_y: float = math.nan
    perimeter_angle: float = math.nan  # nan if not on the ring
    target_x: float = math.nan  # the target estimate (nan: none)
    target_y: float = math.nan
    target_radius: float = math.nan  # radius of the target disc in that estimate (nan: none)
    links: tuple[int, ...] = ()  # self-assembly: ids it is physically linked to
    heading_vote: float = math.nan  # self-assembly: proposed collective heading (nan: not a chain member)

    @property
    def target_known(self) -> bool:
        return math.isfinite(self.target_x) and math.isfinite(self.target_y)


@dataclass
class Action:
    """The controller's answer for one tick."""

    v: float
    omega: float
    layer: int  # the active layer that produced (v, omega)
    chirps: list[ChirpOut] = field(default_factory=list)
    state: Advertised = field(default_factory=Advertised)  # what RobotState tells the neighbours
