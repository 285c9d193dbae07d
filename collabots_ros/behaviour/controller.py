"""One robot's subsumption controller: Perception in, Action out, once per control tick."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from collabots_ros.behaviour.chirp import ChirpRelay
from collabots_ros.behaviour.layers.avoid import AvoidLayer, protect
from collabots_ros.behaviour.layers.congregate import CongregateLayer
from collabots_ros.behaviour.layers.guided import GuidedSearchLayer, Stigmergy
from collabots_ros.behaviour.layers.perimeter import PerimeterLayer, TargetProbe
from collabots_ros.behaviour.layers.shared import Behaviour, Memory, arbitrate
from collabots_ros.behaviour.layers.steering import ring_radius
from collabots_ros.behaviour.layers.wander import WanderLayer
from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.behaviour.perception import Action, Advertised, Layer, Perception
from collabots_ros.trust.plausibility import MapBounds

__all__ = ["BehaviourParams", "Controller"]


class Controller:
    """Layers 0-5 plus the chirp relay; knows only its Perception and its own small memory."""

    # copied at construction into the PSO particle, the light gradient and the target probe: a change
    # of these would not reach them (retune refuses it)
    FIXED_AT_START = frozenset({"pso_w", "pso_c1", "pso_c2", "pso_v_max", "grad_window",
                                "probe_timeout", "probe_max_chord"})

    def __init__(
        self,
        robot_id: int,
        params: BehaviourParams,
        rng: np.random.Generator,
        *,
        assembly: Behaviour | None = None,
        arena: MapBounds | None = None,
        stigmergy: Stigmergy | None = None,
    ) -> None:
        self.robot_id = int(robot_id)
        self.params = params.validate()
        self.rng = rng
        self.memory = Memory(
            robot_id=self.robot_id,
            probe=TargetProbe(probe_timeout=params.probe_timeout, probe_max_chord=params.probe_max_chord),
        )
        self.relay = ChirpRelay(self.robot_id, params, arena)
        self.stigmergy = stigmergy  # the trail follower over the robot's pheromone table (None: no table)
        self.assembly = assembly  # layer 5 (behaviour.assembly.SelfAssembly), None with assembly:=false
        self.layers: list[Behaviour] = [
            AvoidLayer(params),
            WanderLayer(params, rng),
            GuidedSearchLayer(params, rng),
            CongregateLayer(params),
            PerimeterLayer(params),
        ]
        if assembly is not None:
            self.layers.append(assembly)

    def retune(self, params: BehaviourParams) -> None:
        """New behaviour parameters from the next tick on (the layers hold this controller's params object)."""
        fixed = [n for n in sorted(self.FIXED_AT_START) if getattr(params, n) != getattr(self.params, n)]
        if fixed:
            raise ValueError(f"{', '.join(fixed)}: fixed at start-up")
        for f in dataclasses.fields(params):
            setattr(self.params, f.name, getattr(params, f.name))

    def _sense(self, p: Perception) -> list:
        """Refresh the memory from this tick's messages; returns the relays to send."""
        prm, m = self.params, self.memory
        m.neighbours = [
            n for n in p.neighbours.values()
            if n.robot_id != self.robot_id and p.t - n.stamp <= prm.neighbour_ttl
        ]
        best = None
        for n in m.neighbours:
            if (math.isfinite(n.fitness) and math.isfinite(n.best_x) and math.isfinite(n.best_y)
                    and (best is None or n.fitness > best.fitness)):
                best = n
        m.n_best = None if best is None else (np.array([best.best_x, best.best_y]), float(best.fitness))
        claimants = [
            n for n in m.neighbours
            if n.on_target and not (math.isfinite(n.target_x) and math.isfinite(n.target_y))
        ]
        m.claimant = min(claimants, key=lambda n: n.robot_id) if claimants else None
        relays, m.target = self.relay.receive(p.t, p.chirps, m.target, p.neighbours)
        p.chirps = list(self.relay.accepted)  # layer 5 hears only plausible calls
        t = m.target
        if t is not None and p.on_target and math.hypot(p.x - t.x, p.y - t.y) <= t.radius + prm.robot_radius:
            t.grounded = True  # own ground sensor on this estimate's disc: confirmed
        if t is not None and not t.confirmed:
            t.committed = False  # an unconfirmed call is approached, never committed to
        if t is not None and not t.committed and p.t - t.heard > prm.chirp_ttl:
            m.target = None  # the call faded out: back to searching
        return relays

    def step(self, p: Perception) -> Action:
        m = self.memory
        chirps = self._sense(p)
        wishes = [(int(layer.layer), layer.propose(p, m)) for layer in self.layers]
        layer, wish = arbitrate(wishes)
        if self.stigmergy is not None:
            # part of layer 2: the trail takes over from 1-3 when no better cue is there (layers/guided.py)
            trail = self.stigmergy.propose(p, m, layer)
            if trail is not None:
                layer, wish = int(Layer.GUIDED), trail
        top = self.assembly
        # docking and a linked chain touch other robots on purpose: layer 5 may bypass protection then
        unprotected = layer == 5 and bool(getattr(top, "unprotected", False))
        safe = wish if unprotected else protect(wish, p, m, self.params)  # protection has the last word
        chirps.extend(getattr(top, "outbox", []))  # layer 5's own ASSEMBLE calls
        m.commanded_v = safe.v
        if m.target is not None and m.target.confirmed and (m.on_ring or m.target.committed):
            own = self.relay.own_chirp(p.t, m.target)
            if own is not None:
                chirps.append(own)
        return Action(v=safe.v, omega=safe.omega, layer=layer, chirps=chirps, state=self._state(p))

    def _state(self, p: Perception) -> Advertised:
        m = self.memory
        guided = next(layer for layer in self.layers if isinstance(layer, GuidedSearchLayer))
        best = guided.particle.best if guided.particle is not None else None
        # a prober claims the disc even while briefly off it at a chord's end
        state = Advertised(on_target=bool(p.on_target or m.probing), perimeter_angle=m.perimeter_angle)
        if best is not None:
            pos, fit = best
            state.fitness, state.best_x, state.best_y = float(fit), float(pos[0]), float(pos[1])
        if m.target is not None:
            state.target_x, state.target_y, state.target_radius = m.target.x, m.target.y, m.target.radius
        advertised = getattr(self.assembly, "advertised", None)
        if callable(advertised):
            state.links, state.heading_vote = advertised()
        return state

    @property
    def settled(self) -> bool:
        return self.memory.settled

    @property
    def ring_radius(self) -> float:
        """Radius of the ring this robot is heading for (nan while no target is known)."""
        return math.nan if self.memory.target is None else ring_radius(self.memory.target, self.params)
