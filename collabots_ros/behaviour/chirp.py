"""Come-hither chirps: relay by hop count, and the target estimate they carry.

A chirp spreads through the swarm by relay only: each robot re-chirps each (origin, seq) at most
once, with hops + 1 (never beyond max_hops) and strength * chirp_decay.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.behaviour.perception import ChirpHeard, ChirpKind, ChirpOut


@dataclass
class TargetEstimate:
    """Where this robot believes the target area is (its own probe or what chirps told it)."""

    x: float
    y: float
    radius: float
    heard: float  # last time (s) a chirp confirmed it, or the time it was probed
    committed: bool = False  # probed it or reached its ring: never expires


def fuse_estimate(
    target: TargetEstimate | None, chirp: ChirpHeard, t: float, gain: float
) -> TargetEstimate | None:
    """Adopt or move toward a heard estimate (local consensus: x <- x + gain * (x_heard - x)).

    Chirps about a different area (centre farther than the current radius) are ignored, so two
    target areas are never averaged into a point between them.
    """
    if not (math.isfinite(chirp.target_x) and math.isfinite(chirp.target_y)):
        return target
    if not (math.isfinite(chirp.target_radius) and chirp.target_radius > 0):
        return target
    if target is None:
        return TargetEstimate(chirp.target_x, chirp.target_y, chirp.target_radius, t)
    if math.hypot(chirp.target_x - target.x, chirp.target_y - target.y) > target.radius:
        return target
    target.x += gain * (chirp.target_x - target.x)
    target.y += gain * (chirp.target_y - target.y)
    target.radius += gain * (chirp.target_radius - target.radius)
    target.heard = t
    return target


@dataclass
class ChirpRelay:
    """One robot's chirp memory: which calls it already relayed, and its own call sequence."""

    robot_id: int
    params: BehaviourParams
    seq: int = 0
    last_own: float = -math.inf
    seen: dict[tuple[int, int], float] = field(default_factory=dict)
    assemble_calls: list[ChirpHeard] = field(default_factory=list)  # for the assembly layer (5)

    def receive(
        self, t: float, chirps: list[ChirpHeard], target: TargetEstimate | None
    ) -> tuple[list[ChirpOut], TargetEstimate | None]:
        """Relay the new chirps once each and fold their target estimate into ``target``."""
        p = self.params
        relays: list[ChirpOut] = []
        self.assemble_calls = []
        # strongest first: the shortest relay path of a call is the one relayed
        for c in sorted(chirps, key=lambda c: -c.strength):
            key = (c.origin, c.seq)
            if c.origin == self.robot_id or key in self.seen:
                continue
            if t - c.stamp > p.chirp_ttl or c.strength < p.min_strength:
                continue
            self.seen[key] = t
            if c.kind in (ChirpKind.COME_HITHER, ChirpKind.TARGET_FOUND):
                target = fuse_estimate(target, c, t, p.estimate_gain)
            elif c.kind == ChirpKind.ASSEMBLE:
                self.assemble_calls.append(c)
            if c.hops + 1 <= p.max_hops:
                relays.append(
                    ChirpOut(
                        kind=int(c.kind), origin=c.origin, target_x=c.target_x, target_y=c.target_y,
                        target_radius=c.target_radius, strength=c.strength * p.chirp_decay,
                        hops=c.hops + 1, seq=c.seq,
                    )
                )
        # forget keys long after any copy of them could still be travelling
        horizon = t - 4.0 * p.chirp_ttl
        if len(self.seen) > 256:
            self.seen = {k: s for k, s in self.seen.items() if s >= horizon}
        return relays, target

    def own_chirp(self, t: float, target: TargetEstimate) -> ChirpOut | None:
        """A new come-hither call (hops 0, strength 1) once every chirp_period."""
        if t - self.last_own < self.params.chirp_period:
            return None
        self.last_own = t
        self.seq += 1
        self.seen[(self.robot_id, self.seq)] = t
        return ChirpOut(
            kind=int(ChirpKind.COME_HITHER), origin=self.robot_id, target_x=target.x,
            target_y=target.y, target_radius=target.radius, strength=1.0, hops=0, seq=self.seq,
        )
