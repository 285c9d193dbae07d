"""Come-hither chirps: plausibility, relay by hop count, and the target estimate they carry.

A chirp spreads through the swarm by relay only: each robot re-chirps each (origin, seq) at most
once, with hops + 1 (never beyond max_hops) and strength * chirp_decay. With relay_suppress > 0 (off by
default) the relay is counter-based (Ni et al., "The broadcast storm problem in a mobile ad hoc network",
1999): it waits a back-off of up to relay_backoff s, spread over the robots by a hash of (robot, origin,
seq), and is dropped if meanwhile relay_suppress distinct robots were heard passing the same call on: in a
crowd a few relay, not all.

Before a chirp is used or relayed it must be plausible (docs/behaviour.md, "Trusting a chirp"; the checks are
collabots_ros.trust.plausibility's implausible and backed):
- its sender is a robot heard on /swarm/pose (a fresh RobotState) near where the chirp says it is;
- a hops-0 chirp comes from its origin;
- a target chirp is backed by the sender's own RobotState (it advertises the same target area);
- an ASSEMBLE meeting point lies inside the arena this robot knows and near the sender.
A target learnt from chirps is *confirmed* once two distinct heard senders backed it (or this robot's
own ground sensor touched it, or it probed it); until then it may be approached and ringed, but it is
never committed (it fades out with the calls), this robot does not originate calls for it and relays
it at half strength. Estimates of several origins are combined by their median, not taken from the
first.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass, field

from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.behaviour.perception import (
    ASSEMBLE_KINDS,
    ChirpHeard,
    ChirpKind,
    ChirpOut,
    Neighbour,
)
from collabots_ros.trust.plausibility import MapBounds, backed, implausible

UNCONFIRMED_RELAY = 0.5  # relay strength factor of a call this robot has not confirmed
CONFIRMING_SENDERS = 2  # distinct heard senders that confirm a target


@dataclass
class PendingRelay:
    """A relay waiting out its back-off, and the distinct robots heard with the same call meanwhile."""
    out: ChirpOut
    due: float
    senders: set[int]


def backoff_fraction(robot_id: int, origin: int, seq: int) -> float:
    """In [0, 1): where in the back-off this robot relays this call; differs between robots and calls,
    reproducibly, without drawing from the behaviour's random stream."""
    h = (robot_id * 2654435761 + origin * 40503 + seq * 2246822519) & 0xFFFFFFFF
    h ^= h >> 15
    h = (h * 2654435761) & 0xFFFFFFFF
    return (h >> 8) / float(1 << 24)


@dataclass
class TargetEstimate:
    """Where this robot believes the target area is (its own probe or what chirps told it)."""

    x: float
    y: float
    radius: float
    heard: float  # last time (s) a chirp confirmed it, or the time it was probed
    committed: bool = False  # probed it or reached its ring: never expires
    told: bool = False  # learnt from chirps (False: this robot's own probe)
    senders: dict[int, float] = field(default_factory=dict)  # heard senders that backed it -> last time
    grounded: bool = False  # this robot's own ground sensor touched the disc of this estimate

    @property
    def confirmed(self) -> bool:
        return not self.told or self.grounded or len(self.senders) >= CONFIRMING_SENDERS


@dataclass
class ChirpRelay:
    """One robot's chirp memory: which calls it already relayed, and its own call sequence."""

    robot_id: int
    params: BehaviourParams
    arena: MapBounds | None = None  # None: no arena check (the distance to the sender is still checked)
    seq: int = 0
    last_own: float = -math.inf
    seen: dict[tuple[int, int], float] = field(default_factory=dict)
    assemble_calls: list[ChirpHeard] = field(default_factory=list)  # for the assembly layer (5)
    accepted: list[ChirpHeard] = field(default_factory=list)  # this tick's plausible chirps
    origins: dict[int, tuple[float, float, float, float]] = field(default_factory=dict)  # origin -> x, y, r, t
    rejected: dict[str, int] = field(default_factory=dict)  # reason -> count (since start)
    unbacked: int = 0  # target chirps held back: the sender's RobotState advertised no target yet
    fresh_rejections: list[str] = field(default_factory=list)  # this tick's, for the node's counters
    pending: dict[tuple[int, int], PendingRelay] = field(default_factory=dict)  # (origin, seq) -> relay
    relayed: int = 0  # relays sent (since start)
    suppressed: int = 0  # relays dropped: enough robots were heard passing the call on

    def _reject(self, reason: str) -> None:
        self.rejected[reason] = self.rejected.get(reason, 0) + 1
        self.fresh_rejections.append(reason)

    def receive(
        self, t: float, chirps: list[ChirpHeard], target: TargetEstimate | None,
        neighbours: dict[int, Neighbour] | None = None,
    ) -> tuple[list[ChirpOut], TargetEstimate | None]:
        """Check, relay the new plausible chirps once each, and fold their target estimates into ``target``.

        ``neighbours`` are the RobotStates heard (Perception.neighbours); None skips the plausibility
        checks (a caller that has made them)."""
        p = self.params
        relays: list[ChirpOut] = []
        self.assemble_calls, self.accepted, self.fresh_rejections = [], [], []
        told: list[ChirpHeard] = []
        # strongest first: the shortest relay path of a call is the one relayed
        for c in sorted(chirps, key=lambda c: -c.strength):
            key = (c.origin, c.seq)
            if key in self.pending:
                self._heard_again(self.pending[key], c, t, neighbours)
                continue
            if c.origin == self.robot_id or key in self.seen:
                continue
            if t - c.stamp > p.chirp_ttl or c.strength < p.min_strength:
                continue
            is_target = c.kind in (ChirpKind.COME_HITHER, ChirpKind.TARGET_FOUND)
            if neighbours is not None:
                reason = implausible(c, neighbours, t, p, self.arena)
                if reason is None and is_target:
                    ok = backed(c, neighbours[c.sender])
                    if ok is None:
                        self.unbacked += 1  # not seen: a later copy (next seq) may be backed
                        continue
                    if not ok:
                        reason = "target chirp not backed by the sender's RobotState"
                if reason is not None:
                    self._reject(reason)
                    continue
            self.seen[key] = t
            self.accepted.append(c)
            strength = c.strength * p.chirp_decay
            if is_target:
                if math.isfinite(c.target_radius) and c.target_radius > 0:
                    told.append(c)
                    self.origins[c.origin] = (c.target_x, c.target_y, c.target_radius, t)
            elif c.kind in ASSEMBLE_KINDS:
                self.assemble_calls.append(c)
            if c.hops + 1 <= p.max_hops:
                out = ChirpOut(
                    kind=int(c.kind), origin=c.origin, target_x=c.target_x, target_y=c.target_y,
                    target_radius=c.target_radius, strength=strength, hops=c.hops + 1, seq=c.seq,
                )
                if p.relay_suppress > 0:
                    due = t + p.relay_backoff * backoff_fraction(self.robot_id, c.origin, c.seq)
                    self.pending[key] = PendingRelay(out, due, {c.sender})
                else:
                    self.relayed += 1
                    relays.append(out)
        target = self._fold(t, told, target)
        for key, r in list(self.pending.items()):
            if r.due > t:
                continue
            del self.pending[key]
            if 0 < p.relay_suppress <= len(r.senders):
                self.suppressed += 1
                continue
            self.relayed += 1
            relays.append(r.out)
        if target is not None and target.told and not target.confirmed:
            for r in relays:
                if r.kind not in ASSEMBLE_KINDS:
                    r.strength *= UNCONFIRMED_RELAY
        # forget keys long after any copy of them could still be travelling
        horizon = t - 4.0 * p.chirp_ttl
        if len(self.seen) > 256:
            self.seen = {k: s for k, s in self.seen.items() if s >= horizon}
        self.origins = {o: e for o, e in self.origins.items() if t - e[3] <= p.chirp_ttl}
        return relays, target

    def _heard_again(self, r: PendingRelay, c: ChirpHeard, t: float, neighbours: dict[int, Neighbour] | None) -> None:
        """A copy of a call this robot is about to relay: a plausible one from a new robot counts towards
        suppression, and a stronger one (a shorter path) is what gets relayed."""
        if c.sender in r.senders or t - c.stamp > self.params.chirp_ttl:
            return
        if neighbours is not None and implausible(c, neighbours, t, self.params, self.arena) is not None:
            return  # not counted (nor rejected twice: the first copy was the one checked and counted)
        r.senders.add(c.sender)
        strength = c.strength * self.params.chirp_decay
        if strength > r.out.strength:
            r.out.strength, r.out.hops = strength, c.hops + 1

    def _fold(self, t: float, told: list[ChirpHeard], target: TargetEstimate | None) -> TargetEstimate | None:
        """The median of the fresh origins' estimates in this target's area (a robot's own probe stays)."""
        if not told:
            return target
        if target is None:
            first = told[0]
            target = TargetEstimate(first.target_x, first.target_y, first.target_radius, t, told=True)
        area = [c for c in told if math.hypot(c.target_x - target.x, c.target_y - target.y) <= target.radius]
        if not area:
            return target  # calls about a different area: ignored, never averaged with this one
        target.heard = t
        for c in area:
            target.senders[c.sender] = t
        target.senders = {s: h for s, h in target.senders.items() if t - h <= self.params.chirp_ttl}
        if target.told:
            est = [e for e in self.origins.values()
                   if math.hypot(e[0] - target.x, e[1] - target.y) <= target.radius]
            target.x = statistics.median(e[0] for e in est)
            target.y = statistics.median(e[1] for e in est)
            target.radius = statistics.median(e[2] for e in est)
        return target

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
