"""The phases of layer 5 and what a robot does in each: PhaseSteps, the base class of SelfAssembly.

Each step is a method of the layer (its state: phase, call, links, vote): it takes the Perception and the
heard peers, may move the layer to another phase, and returns the layer's wish (None: silent, lower layers
drive).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from collabots_ros.behaviour.assembly.consensus import circular_mean, vote
from collabots_ros.behaviour.layers.shared import Memory
from collabots_ros.behaviour.layers.steering import Wish, clamp, wrap
from collabots_ros.behaviour.perception import Layer, Neighbour, Perception

Peers = dict[int, Neighbour]


class Phase(Enum):
    IDLE = "idle"  # not assembling; lower layers drive
    SCAN = "scan"  # held at a lip: turning in place to find the lip's normal before calling
    CALLER = "caller"  # blocked by the terrain: chirps the call (the layer stays silent otherwise)
    GOTO = "goto"  # heading for the meeting point or the queue behind the chain's tail
    DOCK = "dock"  # lined up behind the tail: driving into contact and asking for a link
    MEMBER = "member"  # part of a standing chain (a seed is a member with no links)
    CROSS = "cross"  # the chain drives the agreed heading
    RELEASE = "release"  # across: detaching
    STUCK = "stuck"  # blocked on the way to the meeting point: silent, so not counted as a joiner
    DONE = "done"  # crossed; lower layers drive again, this call is ignored from now on


@dataclass
class Call:
    origin: int
    mx: float  # meeting point
    my: float
    heard: float
    crossing: float = math.nan  # heading from M towards the caller's lip (the way the chain must go)
    hinged: bool = False  # a ramp's call: a hinged chain of ramp_chain_length (else a gap's, rigid)


# the lip scan: slow enough that one control tick turns the sensor point by a few degrees only
SCAN_OMEGA = 0.6  # rad/s
SCAN_SWEEP = math.radians(100.0)  # rad either side of the heading at most: a lip seen that wide is a corner
SCAN_TIMEOUT = 12.0  # s; then the heading at the lip is taken as the way across


@dataclass
class LipScan:
    """A robot held at a lip turns left until its cliff sensor reads floor, then right until it reads
    floor again: for a straight lip the arc of yaws that read a drop is symmetric about the lip's normal,
    so the middle of the arc is the way straight across (the chain's shortest path over the trench)."""

    t0: float
    yaw0: float
    left: float = math.nan  # the yaw, relative to yaw0, where the drop ended turning left

    def step(self, p: Perception, drop: bool) -> tuple[float | None, float]:
        """(the normal or None while scanning, the turn rate to command)."""
        rel = wrap(p.yaw - self.yaw0)
        if p.t - self.t0 > SCAN_TIMEOUT:
            return (self.yaw0 if not math.isfinite(self.left) else wrap(self.yaw0 + 0.5 * self.left)), 0.0
        if not math.isfinite(self.left):
            if not drop or rel > SCAN_SWEEP:
                self.left = rel
            return None, SCAN_OMEGA
        if (not drop and rel < 0.0) or rel < -SCAN_SWEEP:
            return wrap(self.yaw0 + 0.5 * (self.left + rel)), 0.0
        return None, -SCAN_OMEGA


class PhaseSteps:
    """What SelfAssembly (layer.py, its one subclass) does in each phase. The steps read and move the
    layer's own state (phase, call, links, vote, detector), which SelfAssembly.__init__ sets up."""

    def step_phase(self, p: Perception, peers: Peers, m: Memory, drop: bool = False) -> Wish | None:
        """The wish of the current phase (CALLER and STUCK are silent and never get here)."""
        if self.phase is Phase.SCAN:
            return self.scan_lip(p, drop)
        if (self.phase is Phase.GOTO and not math.isfinite(p.cliff) and self.detect.pushing(p)
                and self.detect.blocked(p, peers, m, travelled=False)):
            self.phase = Phase.STUCK  # e.g. fell into the trench before the call arrived
            return None
        run = self.STEPS.get(self.phase)
        return run(self, p, peers) if run is not None else None  # IDLE, DONE: silent


    # -- who is who around the call -----------------------------------------------------------------------
    def members(self, peers: Peers) -> list[Neighbour]:
        """Heard chain members (they advertise a heading vote) near this call's meeting point."""
        c = self.call
        assert c is not None
        return [n for n in peers.values()
                if math.isfinite(getattr(n, "heading_vote", math.nan))
                and math.hypot(n.x - c.mx, n.y - c.my) <= self.params.chain_reach]


    def joiners(self, peers: Peers) -> list[Neighbour]:
        """Heard robots answering this call: layer 5, not members (callers and stuck robots do not speak)."""
        c, prm = self.call, self.params
        assert c is not None
        return [n for n in peers.values()
                if n.layer == Layer.ASSEMBLY and not math.isfinite(getattr(n, "heading_vote", math.nan))
                and not getattr(n, "links", ())
                and math.hypot(n.x - c.mx, n.y - c.my) <= prm.chain_reach]


    # -- the phases ----------------------------------------------------------------------------------------
    def scan_lip(self, p: Perception, drop: bool) -> Wish:
        """SCAN: turn in place at the lip; then call with the lip's normal as the way across, or join a call
        heard meanwhile."""
        assert self.scan is not None
        normal, omega = self.scan.step(p, drop)
        if normal is None:
            return Wish(0.0, omega)
        self.scan = None
        if self.call is not None:
            self.phase = Phase.GOTO  # another robot called while this one scanned: one call, one chain
        else:
            self.become_caller(p, stranded=False, across=normal)
        return Wish(0.0, 0.0)


    def join(self, p: Perception, peers: Peers) -> Wish:
        """GOTO and DOCK: seed a chain at M, or queue at the nearer end of the chain there and dock onto it."""
        prm, c = self.params, self.call
        assert c is not None
        chain = self.members(peers)
        if not chain:  # no chain here yet: seed one at M
            self.dock_target = None
            if math.hypot(c.mx - p.x, c.my - p.y) <= prm.arrive_radius:
                h = self.own_heading(p)
                self.heading_vote = p.yaw if not math.isfinite(h) else h
                self.phase, self.last_joiner = Phase.MEMBER, p.t
                return Wish(0.0, 0.0)
            self.phase = Phase.GOTO
            return self.goto(p, c.mx, c.my, prm.travel_speed)
        heading = circular_mean([n.heading_vote for n in chain])
        ux, uy = math.cos(heading), math.sin(heading)
        if any(math.hypot(n.vx, n.vy) > 0.05 for n in chain):
            # the chain has left: keep out of its path, then seed a new one at M
            return self.stand_aside(p, chain, ux, uy)
        # dock at the nearer end of the chain (members advertise positions and the chain's heading),
        # lined up on its axis, facing it: sigma = +1 the head, -1 the tail
        proj = [n.x * ux + n.y * uy for n in chain]
        mid = 0.5 * (max(proj) + min(proj))
        # a ramp's chain has its head at the foot: its joiners all dock at the tail (the head end is uphill)
        sigma = 1.0 if p.x * ux + p.y * uy > mid and not self.hinged else -1.0
        end = max(chain, key=lambda n: sigma * (n.x * ux + n.y * uy))
        gap = 2 * prm.robot_radius + 0.005
        dx, dy = end.x + sigma * gap * ux, end.y + sigma * gap * uy  # dock point: touching the end
        sx, sy = dx + sigma * prm.dock_standoff * ux, dy + sigma * prm.dock_standoff * uy
        face = heading if sigma < 0 else wrap(heading + math.pi)
        rank = sum(1 for n in self.joiners(peers)
                   if math.hypot(n.x - sx, n.y - sy) < math.hypot(p.x - sx, p.y - sy))
        if self.phase is Phase.DOCK and self.dock_target == end.robot_id:
            self.dock_heading = heading
            err = wrap(face - p.yaw)
            d = math.hypot(end.x - p.x, end.y - p.y)
            if abs(err) > prm.align_tolerance and d > prm.contact_range:
                return Wish(0.0, self.turn(err))
            if d <= prm.contact_range - 0.01:
                if abs(err) > 2.0 * prm.align_tolerance:
                    # a crooked link makes a chain that drives crabwise and twists: back off and retry
                    return Wish(-prm.dock_speed, self.turn(err))
                self.book.request(p.t, end.robot_id, True, prm.link_retry)
                return Wish(0.0, 0.0)
            # drive at the dock point along the axis: correct the sideways offset through the heading, less
            # and less near contact, so the joiner arrives square to the end
            lat = -(p.x - dx) * math.sin(face) + (p.y - dy) * math.cos(face)
            fade = max(0.0, min(1.0, (d - prm.contact_range) / 0.1))
            want = face - fade * max(-0.25, min(0.25, 3.0 * lat))
            return Wish(prm.dock_speed, self.turn(wrap(want - p.yaw)))
        # later joiners wait beside the staging point (on their own side), out of the docking corridor
        side = 1.0 if -(p.x - sx) * uy + (p.y - sy) * ux >= 0 else -1.0
        qx, qy = sx - side * rank * prm.queue_spacing * uy, sy + side * rank * prm.queue_spacing * ux
        if rank == 0 and math.hypot(sx - p.x, sy - p.y) <= prm.arrive_radius:
            self.phase, self.dock_target = Phase.DOCK, end.robot_id
            return Wish(0.0, self.turn(wrap(face - p.yaw)))
        self.phase = Phase.GOTO
        return self.goto(p, qx, qy, prm.travel_speed)


    def stand_aside(self, p: Perception, chain: list[Neighbour], ux: float, uy: float) -> Wish:
        """A joiner ahead of a chain that drives off stands in its way (one queued at the head end stands
        between the head and the lip: seen over real processes, the chain stalled on it and pushed it into
        the trench). Ahead of the chain and within its corridor, it moves out sideways, to the side with more
        room inside the arena; elsewhere it waits where it is."""
        prm = self.params
        head = max(n.x * ux + n.y * uy for n in chain)
        cx = sum(n.x for n in chain) / len(chain)
        cy = sum(n.y for n in chain) / len(chain)

        def lateral(x: float, y: float) -> float:  # offset from the chain's axis, left > 0
            return -(x - cx) * uy + (y - cy) * ux

        lat = lateral(p.x, p.y)
        corridor = 4.0 * prm.robot_radius + 0.05  # the chain's half width, this robot's and a margin
        if p.x * ux + p.y * uy < head - 2.0 * prm.robot_radius or abs(lat) >= corridor:
            return Wish(0.0, 0.0)
        out = corridor + 0.1 - abs(lat)  # how far to move out sideways
        # out to either side, kept inside the arena; the nearer way out first, so it wins a tie
        sides = (1.0, -1.0) if lat >= 0 else (-1.0, 1.0)
        targets = [self.inside(p.x - side * out * uy, p.y + side * out * ux) for side in sides]
        tx, ty = max(targets, key=lambda q: abs(lateral(*q)))
        return self.goto(p, tx, ty, prm.travel_speed)


    def member(self, p: Perception, peers: Peers) -> Wish:
        """MEMBER: vote, wait for joiners, set off when the chain is long enough or no one else comes."""
        prm = self.params
        self.update_vote(p, peers)
        if not self.links and self.call is not None:
            # an unlinked seed yields to a lower-id seed nearby (two arrived at once)
            for n in self.members(peers):
                if not getattr(n, "links", ()) and n.robot_id < self.robot_id:
                    self.phase, self.heading_vote = Phase.GOTO, math.nan
                    return self.join(p, peers)
            err = wrap(self.heading_vote - p.yaw)
            if abs(err) > 0.5 * prm.align_tolerance:
                return Wish(0.0, self.turn(err))  # the seed faces the heading the chain will drive
        if self.call is not None and self.joiners(peers):
            self.last_joiner = p.t
        size = len(self.book.component(peers))
        waited = p.t - self.last_joiner if math.isfinite(self.last_joiner) else 0.0
        # a ramp needs its force budget: the hinged chain waits for all ramp_chain_length members
        enough, least = (prm.ramp_chain_length, prm.ramp_chain_length) if self.hinged else (prm.chain_length, prm.chain_min)
        if size >= enough or (size >= least and waited > prm.join_wait):
            self.phase, self.cross_start = Phase.CROSS, p.t
            return self.cross(p, peers)
        # a member that hears the chain moving goes with it, if the chain is one that sets off (a joiner
        # bumping a pair is not a chain driving off: a pair set off that way over real processes)
        for rid in (self.links if size >= least else ()):
            n = peers.get(rid)
            if n is not None and getattr(n, "layer", 0) == Layer.ASSEMBLY and math.hypot(n.vx, n.vy) > 0.08:
                self.phase, self.cross_start = Phase.CROSS, p.t
                return self.cross(p, peers)
        return Wish(0.0, 0.0)


    def cross(self, p: Perception, peers: Peers) -> Wish:
        """CROSS: drive the agreed heading until the rear-most member is past the line; back off a stall."""
        prm, c = self.params, self.call
        self.update_vote(p, peers)
        comp = self.book.component(peers)
        if self.hinged and len(comp) > self.cross_size:
            # a hinged chain held on a ramp keeps its height and stands, so joiners dock at its tail as at a
            # waiting chain: each is force it lacked, and the crossing clock restarts. In the harness a chain of
            # 8 held below the crest took a ninth on at 36 s and gave up at 40 s, on the ramp (slope_group seed 4)
            if self.cross_size:
                self.cross_start = p.t
            self.cross_size = len(comp)
        h = self.heading_vote if math.isfinite(self.heading_vote) else p.yaw
        ux, uy = math.cos(h), math.sin(h)
        pos = [(p.x, p.y)] + [(peers[r].x, peers[r].y) for r in comp if r in peers]
        rear = min(x * ux + y * uy for x, y in pos)
        # past the call point by pass_margin (a gap), or by ramp_pass (a ramp: over its crest before letting go)
        beyond = (prm.ramp_pass if c.hinged else prm.pass_margin) if c is not None else 0.0
        line = (c.mx * ux + c.my * uy + self.meet_distance(c.hinged) + beyond) if c is not None else -math.inf
        self.across = rear >= line
        backing = p.t < self.back_until
        if rear >= line or not self.links or (self.giving_up and not backing):
            self.phase, self.giving_up, self.cross_size = Phase.RELEASE, False, 0
            return Wish(0.0, 0.0)
        if not backing and p.t - self.cross_start > prm.cross_timeout:
            # give up: first back the whole chain off the trench (detaching over it drops the lead in)
            self.giving_up, self.back_until, backing = True, p.t + prm.back_time, True
        elif (not backing and not self.hinged and p.t - self.cross_start > 2.0 * prm.stuck_time
              and p.t - self.back_until > prm.stuck_time and self.detect.stalled(p)):
            # stalled (the lead against the far lip): every member sees the same stall, all back off together.
            # Only once a whole stuck_time window lies after the last back-off: a window that spans the turn
            # from reversing to driving on nets no progress, and backing off again then walked the chain
            # away from the trench a back-off at a time. A hinged chain on a ramp keeps pushing: backing down
            # gives away height it has no spare force to win back
            self.back_until, backing = p.t + prm.back_time, True
        # a rigid chain cannot turn on its wheels: drive along its axis, only trimming the heading;
        # a member that docked at the head faces backwards and drives in reverse
        sign = 1.0 if math.cos(wrap(h - p.yaw)) >= 0 else -1.0
        axis = h if sign > 0 else wrap(h + math.pi)
        omega = max(-0.3, min(0.3, prm.k_heading * wrap(axis - p.yaw)))
        return Wish((-sign if backing else sign) * prm.chain_speed, omega)


    def release(self, p: Perception, peers: Peers) -> Wish | None:
        """RELEASE: ask the world to detach every link; then DONE (across) or IDLE (the chain gave up)."""
        for other in sorted(self.links):
            self.book.request(p.t, other, False, self.params.link_retry)
        if self.links:
            return Wish(0.0, 0.0)
        crossed_heading = self.heading_vote
        self.phase, self.heading_vote = Phase.DONE, math.nan
        self.detect.track.clear()
        if self.call is not None and self.across:
            self.served[self.call.origin] = (self.call.mx, self.call.my)
            self.crossed_heading = crossed_heading
        elif not self.across:
            self.phase = Phase.IDLE  # the chain gave up short of the line: free to call or join again
        self.call, self.calling, self.across = None, False, False
        return None

    STEPS = {Phase.GOTO: join, Phase.DOCK: join, Phase.MEMBER: member, Phase.CROSS: cross, Phase.RELEASE: release}


    # -- pieces --------------------------------------------------------------------------------------------
    def update_vote(self, p: Perception, peers: Peers) -> None:
        """The heading consensus among linked members, pulled by each member's own idea of the way across."""
        linked = [getattr(peers[r], "heading_vote", math.nan) for r in self.links if r in peers]
        # while driving only the call's crossing direction still pulls (the members that know it share it);
        # the noisy light slope is left out so that the chain converges and does not drift off the normal
        if self.phase is Phase.CROSS:
            own = self.call.crossing if self.call is not None else math.nan
        else:
            own = self.own_heading(p)
        self.heading_vote = vote(self.heading_vote, p.yaw, linked, own, self.params.vote_self)


    def turn(self, err: float) -> float:
        return clamp(self.params.k_heading * err, self.params.max_omega)


    def goto(self, p: Perception, x: float, y: float, speed: float) -> Wish:
        dx, dy = x - p.x, y - p.y
        d = math.hypot(dx, dy)
        if d < 1e-6:
            return Wish(0.0, 0.0)
        err = wrap(math.atan2(dy, dx) - p.yaw)
        v = min(speed, 1.0 * d) * max(math.cos(err), 0.0) if abs(err) < 1.2 else 0.0
        return Wish(v, self.turn(err))
