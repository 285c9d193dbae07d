"""SelfAssembly: layer 5 as a Behaviour (`.layer`, `.propose(p, m)`): senses, hears and makes calls, and
runs its phase's step (PhaseSteps, phases.py) with the detection (detect.py) and links (links.py) it keeps."""

from __future__ import annotations

import math

from collabots_ros.behaviour.assembly.consensus import circular_mean
from collabots_ros.behaviour.assembly.detect import TerrainDetector
from collabots_ros.behaviour.assembly.links import LinkBook
from collabots_ros.behaviour.assembly.params import AssemblyParams
from collabots_ros.behaviour.assembly.phases import Call, LipScan, Phase, PhaseSteps
from collabots_ros.trust.plausibility import MapBounds
from collabots_ros.behaviour.gradient import LightSlope
from collabots_ros.behaviour.layers.shared import Memory
from collabots_ros.behaviour.layers.steering import Wish
from collabots_ros.behaviour.perception import (
    ASSEMBLE_KINDS,
    ChirpHeard,
    ChirpKind,
    ChirpOut,
    Layer,
    Neighbour,
    Perception,
)

# m: a meeting point is kept this far inside the arena the robot knows (a body and a half from the wall,
# so that a chain seeded there can be docked at from either end)
MEET_MARGIN = 0.25
# m: a ramp's meeting point is kept this far inside: a hinged chain grown beside a wall scraped it with its
# lead on the ramp and turned (over real processes, slope_group seed 3). A ramp as wide as the arena can be
# climbed anywhere, so moving M off the wall costs nothing; a gap may lie in a corridor (gap_narrow: 1.5 m)
RAMP_MEET_MARGIN = 0.6


class SelfAssembly(PhaseSteps):
    """Layer 5 behaviour (Behaviour protocol: `.layer`, `.propose(p, m)`) with its state machine.
    `arena`: the rectangle the robot knows it lives in; a meeting point is kept inside it."""

    layer = int(Layer.ASSEMBLY)

    def __init__(self, robot_id: int, params: AssemblyParams | None = None, arena: MapBounds | None = None) -> None:
        self.robot_id = int(robot_id)
        self.params = params if params is not None else AssemblyParams()
        self.arena = arena
        self.phase = Phase.IDLE
        self.call: Call | None = None
        # origin -> meeting point of the calls this robot has answered by crossing: the same origin may
        # call again at the next trench, with another meeting point
        self.served: dict[int, tuple[float, float]] = {}
        self.crossed_heading = math.nan  # the way the last chain this robot crossed with went
        self.book = LinkBook(self.robot_id)
        self.detect = TerrainDetector(self.params)
        self.outbox: list[ChirpOut] = []  # own ASSEMBLE chirps to send this tick
        self.heading_vote = math.nan
        # own and heard samples, every one kept: heard readings arrive interleaved with the own
        self.slope = LightSlope(window=self.params.heading_window, min_samples=8, drop_repeats=False)
        self.seq = 0
        self.last_chirp = -math.inf
        self.called_at = math.nan
        self.last_joiner = math.nan
        self.cross_start = math.nan
        self.cross_size = 0  # the most members the chain had while crossing (a hinged chain grows while held)
        self.dock_target: int | None = None
        self.dock_heading = math.nan  # the chain's heading while docking: the new member's first vote
        self.calling = False  # this robot's own call is out (it chirps while it is not yet crossing)
        self.across = False  # the chain's rear-most member got past the line (the crossing succeeded)
        self.back_until = -math.inf  # sim time until which the chain reverses (stalled, or giving up)
        self.giving_up = False
        self.scan: LipScan | None = None  # the turn in place at a lip that finds its normal
        self._seen_samples: set[tuple[int, float]] = set()  # (robot_id, stamp) of heard samples already added

    # -- the links, as the robot node and the tests see them -------------------------------------------
    @property
    def links(self) -> set[int]:
        return self.book.links

    @links.setter
    def links(self, ids: set[int]) -> None:
        self.book.links = set(ids)

    @property
    def link_requests(self) -> list[tuple[int, bool]]:
        """(other_id, attach) to send this tick."""
        return self.book.requests

    @property
    def _link_heard(self) -> dict[int, float]:
        return self.book.heard

    @_link_heard.setter
    def _link_heard(self, heard: dict[int, float]) -> None:
        self.book.heard = dict(heard)

    @property
    def _links_seen(self) -> set[int]:
        return self.book.seen

    @_links_seen.setter
    def _links_seen(self, ids: set[int]) -> None:
        self.book.seen = set(ids)

    # -- the robot node's side -----------------------------------------------------------------
    @property
    def unprotected(self) -> bool:
        """Docking and the linked chain touch other robots on purpose: the protection filter must not stop them."""
        return self.phase in (Phase.DOCK, Phase.MEMBER, Phase.CROSS, Phase.RELEASE)

    @property
    def hinged(self) -> bool:
        """The call this robot answers is a ramp's: its links are hinged (a gap's are rigid)."""
        return self.call is not None and self.call.hinged

    def advertised(self) -> tuple[tuple[int, ...], float]:
        """RobotState fields: links (sorted ids) and heading_vote (nan unless a chain member)."""
        return tuple(sorted(self.links)), float(self.heading_vote)

    def link_result(self, other: int, attach: bool, ok: bool) -> None:
        """The world's answer to a link request (World.attach/detach or the /world/link service)."""
        if self.book.result(int(other), attach, ok) and self.phase is Phase.DOCK:
            self.phase, self.heading_vote = Phase.MEMBER, self.dock_heading

    # -- Behaviour protocol ----------------------------------------------------------------------
    def propose(self, p: Perception, m: Memory) -> Wish | None:
        wish = self._propose(p, m)
        travelling = self.phase is Phase.GOTO and wish is not None
        self.detect.note_wish(p.t, wish.v if travelling else None)
        return wish

    def _propose(self, p: Perception, m: Memory) -> Wish | None:
        self.book.requests, self.outbox = [], []
        peers = {n.robot_id: n for n in m.neighbours if n.robot_id != self.robot_id}
        self._sense(p, peers)
        self.book.sync(p.t, peers, self.params.link_ttl)
        self._hear_calls(p)
        self._learn_crossing(peers)
        drop = self.detect.observe(p, m.commanded_v)
        if self.phase in (Phase.IDLE, Phase.DONE):
            # DONE too: a robot that crossed one trench is held at the next lip like any other (its own
            # light-ahead test keeps it from calling at the lip it just crossed, which lies behind it)
            if self.detect.at_cliff(p, self.slope):
                self.phase, self.scan = Phase.SCAN, LipScan(p.t, p.yaw)  # find the lip's normal first
            elif not math.isfinite(p.cliff) and self.detect.blocked(p, peers, m):
                self.become_caller(p, stranded=True)
            elif self.call is None and self.detect.at_ramp(p, peers, m, self.slope):
                self.become_caller(p, stranded=False, across=self.ramp_heading(p), hinged=True)
            elif self.call is not None:
                self.phase = Phase.GOTO
        self._chirp_call(p)
        wish = None if self.phase in (Phase.CALLER, Phase.STUCK) else self.step_phase(p, peers, m, drop)
        if drop and self.phase not in (Phase.MEMBER, Phase.CROSS, Phase.RELEASE):
            # the cliff guard: never drive over a drop on one's own wheels (turning in place is safe)
            return Wish(0.0, 0.0 if wish is None else wish.omega)
        return wish

    def own_heading(self, p: Perception) -> float:
        """The way across as this robot knows it: the call's crossing direction, else its light slope."""
        c = self.call
        if c is not None and math.isfinite(c.crossing):
            return c.crossing
        return self.slope.heading(p.t)

    # -- sensing and calls -----------------------------------------------------------------------------
    def _sense(self, p: Perception, peers: dict[int, Neighbour]) -> None:
        self.slope.add(p.t, p.x, p.y, p.light)
        for n in peers.values():
            if (n.robot_id, n.stamp) not in self._seen_samples:
                # a RobotState's fitness is its reading at (best_x, best_y) when it names them (the robot
                # node's PSO best), else at its own position (the harness)
                bx, by = (n.best_x, n.best_y) if math.isfinite(n.best_x) and math.isfinite(n.best_y) else (n.x, n.y)
                self.slope.add(n.stamp, bx, by, n.fitness)
        self._seen_samples = {(n.robot_id, n.stamp) for n in peers.values()}

    def _hear_calls(self, p: Perception) -> None:
        for c in p.chirps:
            if c.kind not in ASSEMBLE_KINDS or c.origin == self.robot_id:
                continue
            if not (math.isfinite(c.target_x) and math.isfinite(c.target_y)) or self.was_served(c):
                continue
            if self.phase in (Phase.CALLER, Phase.STUCK):
                continue
            if self.phase is Phase.DONE:
                if self.behind(p, c):
                    continue  # a call from the side it came from: it does not go back over
                self.phase = Phase.IDLE  # a new call, not the one this robot crossed for
            committed = bool(self.links) or self.phase in (Phase.CROSS, Phase.RELEASE)
            if self.call is None or (c.origin < self.call.origin and not committed):
                if self.call is not None and self.phase is Phase.MEMBER:
                    self.phase, self.heading_vote = Phase.GOTO, math.nan  # an unlinked seed moves over
                self.calling = False  # a lower origin's call wins over my own
                self.call = Call(c.origin, c.target_x, c.target_y, p.t,  # the lowest origin wins
                                 hinged=c.kind == ChirpKind.ASSEMBLE_HINGED)
            elif c.origin == self.call.origin:
                self.call.heard = p.t
            if (c.origin == self.call.origin and not math.isfinite(self.call.crossing) and c.hops == 0
                    and not self.call.hinged):
                # the caller meets its helpers on the line M -> lip, so M -> caller is the crossing direction.
                # Not for a ramp: its M, 0.4 m behind, is moved 0.6 m off a near wall, and M -> caller then
                # pointed up to 41 deg into the wall (over real processes the chains drove into it); a ramp
                # chain takes its heading from its seed's vote (the caller's way up) and the members' light
                # slopes
                d = math.hypot(c.x - c.target_x, c.y - c.target_y)
                if d > 0.5 * self.meet_distance(self.call.hinged):
                    self.call.crossing = math.atan2(c.y - c.target_y, c.x - c.target_x)

    def _learn_crossing(self, peers: dict[int, Neighbour]) -> None:
        """Out of range of the caller's first chirps, its RobotState tells the way too: from the lip it drives
        back to M along the line, so M -> caller is the crossing direction while it is far from M."""
        c = self.call
        if c is None or c.hinged or math.isfinite(c.crossing) or c.origin not in peers:
            return  # a ramp's M may have been moved off a wall: M -> caller is no heading (_hear_calls)
        n = peers[c.origin]
        if math.hypot(n.x - c.mx, n.y - c.my) > 0.5 * self.meet_distance(c.hinged):
            c.crossing = math.atan2(n.y - c.my, n.x - c.mx)

    def ramp_heading(self, p: Perception) -> float:
        """The way up a ramp, from two estimates the robot has (it senses no tilt): the yaw it pushed along (one
        robot stalls only within 27 deg of a 20 deg ramp's fall line, where m g sin a cos phi > max_drive_force)
        and its light slope (the light it climbs to), averaged. Either alone failed over real processes: the
        yaw led a chain 25 deg askew into the wall; the light slope, pointing away from a near wall, grew the
        chain's tail into it. The mean of the two is never further off the fall line than the worse one."""
        h = self.slope.heading(p.t)
        return p.yaw if not math.isfinite(h) else circular_mean([p.yaw, h])

    def meet_distance(self, hinged: bool) -> float:
        """How far behind its caller a call (a ramp's: `hinged`) meets: a gap's chain grows at its head towards the lip, so it
        meets meet_back behind; a ramp's chain grows back from the foot."""
        return self.params.ramp_meet_back if hinged else self.params.meet_back

    def behind(self, p: Perception, c: ChirpHeard) -> bool:
        """The call's meeting point lies behind this robot, against the way it last crossed. Over real
        processes robots that had climbed a ramp went back down to answer the two left below (a chain needs
        8) and the swarm never stayed up (slope_group seed 2 at 1b28b36); a call at the next trench lies
        ahead and is answered."""
        h = self.crossed_heading
        return math.isfinite(h) and (c.target_x - p.x) * math.cos(h) + (c.target_y - p.y) * math.sin(h) < 0.0

    def was_served(self, c: ChirpHeard) -> bool:
        """A call this robot already crossed for: same origin, meeting point within chain_reach."""
        m = self.served.get(c.origin)
        return m is not None and math.hypot(c.target_x - m[0], c.target_y - m[1]) <= self.params.chain_reach

    def become_caller(self, p: Perception, stranded: bool, across: float | None = None,
                      hinged: bool = False) -> None:
        """stranded: stopped by the terrain itself (fell in): it stays and only chirps. Otherwise (held at
        a lip by its cliff sensor, or at a ramp's foot: `hinged`) it calls and then answers its own call
        like any joiner; `across` is the lip's normal from the scan (else the heading)."""
        self.called_at, self.calling = p.t, True
        self.phase = Phase.CALLER if stranded else Phase.GOTO
        h = p.yaw if across is None or not math.isfinite(across) else across
        # meet behind me, against the way across: the hazard lies ahead
        back = self.meet_distance(hinged)
        mx, my = self.inside(p.x - back * math.cos(h), p.y - back * math.sin(h),
                             RAMP_MEET_MARGIN if hinged else MEET_MARGIN)
        self.call = Call(self.robot_id, mx, my, p.t, crossing=h, hinged=hinged)

    def inside(self, x: float, y: float, margin: float = MEET_MARGIN) -> tuple[float, float]:
        """(x, y) moved to `margin` inside the known arena, if it lies nearer the walls or beyond them.
        A lip scanned near a wall can give a normal that points M behind that wall; nobody could reach it."""
        a = self.arena
        if a is None:
            return x, y
        m = min(margin, 0.5 * (a.x_max - a.x_min), 0.5 * (a.y_max - a.y_min))
        return min(max(x, a.x_min + m), a.x_max - m), min(max(y, a.y_min + m), a.y_max - m)

    def _chirp_call(self, p: Perception) -> None:
        """Chirp the own call every chirp_period while it is out and the chain has not left."""
        prm, c = self.params, self.call
        if not self.calling or c is None or c.origin != self.robot_id:
            self.calling = False
            return
        if self.phase in (Phase.CROSS, Phase.RELEASE, Phase.DONE):
            return
        if p.t - self.called_at <= prm.call_duration and p.t - self.last_chirp >= prm.chirp_period:
            self.last_chirp, self.seq = p.t, self.seq + 1
            kind = ChirpKind.ASSEMBLE_HINGED if c.hinged else ChirpKind.ASSEMBLE
            self.outbox.append(ChirpOut(kind=int(kind), origin=self.robot_id, target_x=c.mx,
                                        target_y=c.my, target_radius=0.0, strength=1.0, hops=0, seq=self.seq))


def assemble_calls(chirps: list[ChirpHeard]) -> list[ChirpHeard]:
    """The ASSEMBLE and ASSEMBLE_HINGED chirps among those heard (what ChirpRelay.assemble_calls keeps)."""
    return [c for c in chirps if c.kind in ASSEMBLE_KINDS]
