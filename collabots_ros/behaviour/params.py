"""Every parameter of the collective behaviour, with defaults (SI units: m, s, rad).

Validated at construction (__post_init__, ValueError naming the field), as AssemblyParams is: an invalid
BehaviourParams never exists.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields


class BehaviourError(ValueError):
    """A behaviour parameter or input the layers cannot work with; the message names it."""


@dataclass
class BehaviourParams:
    # motion limits and body
    max_speed: float = 0.2  # m/s
    max_omega: float = 1.5  # rad/s
    robot_radius: float = 0.08  # m
    k_heading: float = 2.0  # omega = k_heading * heading error
    # layer 0: protection (safety filter) and avoidance
    avoid_distance: float = 0.15  # clearance (m, body surface to obstacle) where slowing starts
    stop_distance: float = 0.03  # clearance where forward motion stops
    safety_cone: float = 1.0  # half-angle (rad) of the sector checked in the direction of travel
    k_avoid: float = 1.5  # rad/s of turn-away at zero clearance
    neighbour_ttl: float = 1.0  # s; older RobotStates are ignored
    # layer 1: wander (run-and-tumble with Levy-distributed run lengths)
    wander_speed: float = 0.15
    levy_mu: float = 1.5  # Pareto exponent of run lengths, P(l) ~ l^-(mu+1)
    wander_min_run: float = 0.3  # m
    wander_max_run: float = 3.0  # m
    wander_sigma: float = 0.3  # rad/sqrt(s), heading diffusion during a run
    # layer 2: guided search (PSO on the light reading)
    light_threshold: float = 0.15  # guided search speaks only above this light/swarm-best fitness
    pso_period: float = 0.5  # s between particle updates
    pso_w: float = 0.7298
    pso_c1: float = 1.49618
    pso_c2: float = 1.49618
    pso_v_max: float = 0.2
    pso_min_speed: float = 0.1  # m/s; floor on the PSO speed so a converged swarm keeps climbing
    grad_window: float = 3.0  # s of own (position, light) samples behind the slope estimate
    grad_speed: float = 0.15  # m/s added along the own light slope when it is significant
    grad_min: float = 0.03  # 1/m; smaller slopes are noise (light noise 0.01 over ~0.4 m runs)
    separation: float = 0.45  # m, centre distance under which a heard neighbour repels (guided layer)
    k_separation: float = 0.3  # m/s of repulsion at zero distance
    # chirps (layer 3 input)
    chirp_period: float = 1.0  # s between own come-hither chirps
    max_hops: int = 5
    chirp_ttl: float = 5.0  # s; target knowledge from chirps expires after this without a new chirp
    chirp_decay: float = 0.8  # strength *= chirp_decay per hop
    min_strength: float = 0.0  # chirps weaker than this are neither used nor relayed
    # relay suppression (counter-based broadcast), off by default: with relay_suppress > 0 a new call is
    # relayed after a back-off of up to relay_backoff s, and not at all if relay_suppress robots were heard
    # passing it on meanwhile. Off (0), every robot relays every call at once: O(N^2) chirps once the target
    # is found. Not the default: 20 robots over real processes formed the perimeter less often with it on
    # (docs/behaviour.md, "Relay suppression").
    relay_backoff: float = 0.3  # s
    relay_suppress: int = 0
    # layer 3: congregation
    congregate_speed: float = 0.2
    yield_distance: float = 0.8  # m kept from a neighbour probing the disc, before its call
    # layer 4: perimeter formation
    perimeter_radius: float | None = None  # None => target_radius + robot_radius + ring_margin
    ring_margin: float = 0.3  # m; ring radius = target radius + robot radius + this (room to slot in)
    ring_tolerance: float = 0.04  # m, radial error accepted when settled
    tangential_tolerance: float = 0.01  # m, arc-length error from the gap midpoint accepted when settled
    settle_hysteresis: float = 2.0  # a settled robot moves again when an error exceeds this x tolerance
    ring_capture: float = 0.35  # m; within |d - R| < ring_capture the perimeter layer takes over
    k_radial: float = 1.0  # 1/s
    k_tangential: float = 0.8  # 1/s
    # a body no RobotState explains (a dead robot) in the way to the ring: slide round it (docs/behaviour.md)
    explain_margin: float = 0.08  # m; a ray hit this close to a heard neighbour's body is that neighbour
    detour_hold: float = 2.0  # s of straight approach to the ring after a slide, before the spreading resumes
    # finder's target probe (two chords)
    probe_speed: float = 0.15
    probe_timeout: float = 40.0  # s
    probe_max_chord: float = 3.0  # m
    # stigmergic navigation (behaviour/layers/guided.py, part of layer 2; docs/behaviour.md)
    trails: bool = True  # follow the shared pheromone trails when no better cue is there (false: never)
    trail_alpha: float = 2.0  # pheromone exponent of the choice rule P ~ tau^alpha * eta^beta
    trail_beta: float = 1.0  # heuristic exponent (eta from link cost and the goal distance); 0 = pheromone only
    trail_threshold: float = 2.0  # pheromone above the floor tau_min that makes a link part of a trail
    trail_reach: float = 1.5  # m; a trail this close is gone to when none runs through the own place
    trail_blocked: float = 3.0  # s pressed against an obstacle before the straight line counts as blocked
    trail_hold: float = 30.0  # s at most a blocked robot keeps to the trail (it leaves once nearer the goal)
    trail_speed: float = 0.15  # m/s along a trail
    trail_relay_hops: int = 3  # a heard deposit is relayed to the own neighbours up to this many times

    SWITCHES = ("trails",)  # the on/off fields (bool); every other field is a number

    def __post_init__(self) -> None:
        self.validate()

    @classmethod
    def from_values(cls, values: dict) -> BehaviourParams:
        """From node parameter values (more names are ignored); perimeter_radius < 0 means derived (None)."""
        bp = {f.name: values[f.name] for f in fields(cls) if f.name in values}
        if bp.get("perimeter_radius") is not None and bp["perimeter_radius"] < 0:
            bp["perimeter_radius"] = None
        return cls(**bp)

    def validate(self) -> BehaviourParams:
        """Raise BehaviourError (a ValueError) naming the first bad parameter; return self when all are valid
        (again, after a field was assigned)."""
        positive = (
            "max_speed", "max_omega", "robot_radius", "k_heading", "avoid_distance", "safety_cone",
            "neighbour_ttl", "levy_mu", "wander_min_run", "wander_max_run", "pso_period", "pso_v_max",
            "grad_window", "grad_speed", "separation",
            "chirp_period", "chirp_ttl", "chirp_decay", "ring_tolerance", "tangential_tolerance",
            "ring_capture", "k_radial", "k_tangential", "probe_speed", "probe_timeout",
            "probe_max_chord", "congregate_speed", "yield_distance", "trail_reach", "trail_blocked",
            "trail_hold", "trail_speed", "explain_margin", "detour_hold",
        )
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "perimeter_radius" and value is None:
                continue
            if f.name in self.SWITCHES:
                if not isinstance(value, bool):
                    raise BehaviourError(f"BehaviourParams.{f.name} must be true or false, got {value!r}")
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise BehaviourError(f"BehaviourParams.{f.name} must be a finite number, got {value!r}")
            if f.name in positive and value <= 0:
                raise BehaviourError(f"BehaviourParams.{f.name} must be > 0, got {value}")
            if value < 0:
                raise BehaviourError(f"BehaviourParams.{f.name} must be >= 0, got {value}")
        for name in ("max_hops", "trail_relay_hops", "relay_suppress"):
            if not isinstance(getattr(self, name), int):
                raise BehaviourError(f"BehaviourParams.{name} must be an int, got {getattr(self, name)!r}")
        if self.stop_distance >= self.avoid_distance:
            raise BehaviourError("BehaviourParams.stop_distance must be < avoid_distance")
        if self.wander_min_run > self.wander_max_run:
            raise BehaviourError("BehaviourParams.wander_min_run must be <= wander_max_run")
        if self.chirp_decay > 1.0:
            raise BehaviourError(f"BehaviourParams.chirp_decay must be in (0, 1], got {self.chirp_decay}")
        if self.settle_hysteresis < 1.0:
            raise BehaviourError(f"BehaviourParams.settle_hysteresis must be >= 1, got {self.settle_hysteresis}")
        if self.perimeter_radius is not None and self.perimeter_radius <= self.robot_radius:
            raise BehaviourError("BehaviourParams.perimeter_radius must be > robot_radius")
        return self
