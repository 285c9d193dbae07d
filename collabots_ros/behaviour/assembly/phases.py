"""The phases of layer 5 and what a robot does in each: the phase dispatch of SelfAssembly.

Each step takes the layer (its state: phase, call, links, vote), the Perception and the heard peers, may
move the layer to another phase, and returns the layer's wish (None: silent, lower layers drive).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING

from collabots_ros.behaviour.assembly.consensus import circular_mean, vote
from collabots_ros.behaviour.layers import Memory, Wish, clamp
from collabots_ros.behaviour.perception import Layer, Neighbour, Perception
from collabots_ros.behaviour.perimeter import wrap

if TYPE_CHECKING:
    from collabots_ros.behaviour.assembly.layer import SelfAssembly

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


def step(a: SelfAssembly, p: Perception, peers: Peers, m: Memory, drop: bool = False) -> Wish | None:
    """The wish of the current phase (CALLER and STUCK are silent and never get here)."""
    if a.phase is Phase.SCAN:
        return scan(a, p, drop)
    if (a.phase is Phase.GOTO and not math.isfinite(p.cliff) and a.detect.pushing(p)
            and a.detect.blocked(p, peers, m, travelled=False)):
        a.phase = Phase.STUCK  # e.g. fell into the trench before the call arrived
        return None
    run = STEPS.get(a.phase)
    return run(a, p, peers) if run is not None else None  # IDLE, DONE: silent


# -- who is who around the call -----------------------------------------------------------------------
def members(a: SelfAssembly, peers: Peers) -> list[Neighbour]:
    """Heard chain members (they advertise a heading vote) near this call's meeting point."""
    c = a.call
    assert c is not None
    return [n for n in peers.values()
            if math.isfinite(getattr(n, "heading_vote", math.nan))
            and math.hypot(n.x - c.mx, n.y - c.my) <= a.params.chain_reach]


def joiners(a: SelfAssembly, peers: Peers) -> list[Neighbour]:
    """Heard robots answering this call: layer 5, not members (callers and stuck robots do not speak)."""
    c, prm = a.call, a.params
    assert c is not None
    return [n for n in peers.values()
            if n.layer == Layer.ASSEMBLY and not math.isfinite(getattr(n, "heading_vote", math.nan))
            and not getattr(n, "links", ())
            and math.hypot(n.x - c.mx, n.y - c.my) <= prm.chain_reach]


# -- the phases ----------------------------------------------------------------------------------------
def scan(a: SelfAssembly, p: Perception, drop: bool) -> Wish:
    """SCAN: turn in place at the lip; then call with the lip's normal as the way across, or join a call
    heard meanwhile."""
    assert a.scan is not None
    normal, omega = a.scan.step(p, drop)
    if normal is None:
        return Wish(0.0, omega)
    a.scan = None
    if a.call is not None:
        a.phase = Phase.GOTO  # another robot called while this one scanned: one call, one chain
    else:
        a.become_caller(p, stranded=False, across=normal)
    return Wish(0.0, 0.0)


def join(a: SelfAssembly, p: Perception, peers: Peers) -> Wish:
    """GOTO and DOCK: seed a chain at M, or queue at the nearer end of the chain there and dock onto it."""
    prm, c = a.params, a.call
    assert c is not None
    chain = members(a, peers)
    if not chain:  # no chain here yet: seed one at M
        a.dock_target = None
        if math.hypot(c.mx - p.x, c.my - p.y) <= prm.arrive_radius:
            h = a.own_heading(p)
            a.heading_vote = p.yaw if not math.isfinite(h) else h
            a.phase, a.last_joiner = Phase.MEMBER, p.t
            return Wish(0.0, 0.0)
        a.phase = Phase.GOTO
        return goto(a, p, c.mx, c.my, prm.travel_speed)
    heading = circular_mean([n.heading_vote for n in chain])
    ux, uy = math.cos(heading), math.sin(heading)
    if any(math.hypot(n.vx, n.vy) > 0.05 for n in chain):
        # the chain has left: keep out of its path, then seed a new one at M
        return stand_aside(a, p, chain, ux, uy)
    # dock at the nearer end of the chain (members advertise positions and the chain's heading),
    # lined up on its axis, facing it: sigma = +1 the head, -1 the tail
    proj = [n.x * ux + n.y * uy for n in chain]
    mid = 0.5 * (max(proj) + min(proj))
    # a ramp's chain has its head at the foot: its joiners all dock at the tail (the head end is uphill)
    sigma = 1.0 if p.x * ux + p.y * uy > mid and not a.hinged else -1.0
    end = max(chain, key=lambda n: sigma * (n.x * ux + n.y * uy))
    gap = 2 * prm.robot_radius + 0.005
    dx, dy = end.x + sigma * gap * ux, end.y + sigma * gap * uy  # dock point: touching the end
    sx, sy = dx + sigma * prm.dock_standoff * ux, dy + sigma * prm.dock_standoff * uy
    face = heading if sigma < 0 else wrap(heading + math.pi)
    rank = sum(1 for n in joiners(a, peers)
               if math.hypot(n.x - sx, n.y - sy) < math.hypot(p.x - sx, p.y - sy))
    if a.phase is Phase.DOCK and a.dock_target == end.robot_id:
        a.dock_heading = heading
        err = wrap(face - p.yaw)
        d = math.hypot(end.x - p.x, end.y - p.y)
        if abs(err) > prm.align_tolerance and d > prm.contact_range:
            return Wish(0.0, turn(a, err))
        if d <= prm.contact_range - 0.01:
            if abs(err) > 2.0 * prm.align_tolerance:
                # a crooked link makes a chain that drives crabwise and twists: back off and retry
                return Wish(-prm.dock_speed, turn(a, err))
            a.book.request(p.t, end.robot_id, True, prm.link_retry)
            return Wish(0.0, 0.0)
        # drive at the dock point along the axis: correct the sideways offset through the heading, less
        # and less near contact, so the joiner arrives square to the end
        lat = -(p.x - dx) * math.sin(face) + (p.y - dy) * math.cos(face)
        fade = max(0.0, min(1.0, (d - prm.contact_range) / 0.1))
        want = face - fade * max(-0.25, min(0.25, 3.0 * lat))
        return Wish(prm.dock_speed, turn(a, wrap(want - p.yaw)))
    # later joiners wait beside the staging point (on their own side), out of the docking corridor
    side = 1.0 if -(p.x - sx) * uy + (p.y - sy) * ux >= 0 else -1.0
    qx, qy = sx - side * rank * prm.queue_spacing * uy, sy + side * rank * prm.queue_spacing * ux
    if rank == 0 and math.hypot(sx - p.x, sy - p.y) <= prm.arrive_radius:
        a.phase, a.dock_target = Phase.DOCK, end.robot_id
        return Wish(0.0, turn(a, wrap(face - p.yaw)))
    a.phase = Phase.GOTO
    return goto(a, p, qx, qy, prm.travel_speed)


def stand_aside(a: SelfAssembly, p: Perception, chain: list[Neighbour], ux: float, uy: float) -> Wish:
    """A joiner ahead of a chain that drives off stands in its way (one queued at the head end stands
    between the head and the lip: seen over real processes, the chain stalled on it and pushed it into
    the trench). Ahead of the chain and within its corridor, it moves out sideways, to the side with more
    room inside the arena; elsewhere it waits where it is."""
    prm = a.params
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
    targets = [a.inside(p.x - side * out * uy, p.y + side * out * ux) for side in sides]
    tx, ty = max(targets, key=lambda q: abs(lateral(*q)))
    return goto(a, p, tx, ty, prm.travel_speed)


def member(a: SelfAssembly, p: Perception, peers: Peers) -> Wish:
    """MEMBER: vote, wait for joiners, set off when the chain is long enough or no one else comes."""
    prm = a.params
    update_vote(a, p, peers)
    if not a.links and a.call is not None:
        # an unlinked seed yields to a lower-id seed nearby (two arrived at once)
        for n in members(a, peers):
            if not getattr(n, "links", ()) and n.robot_id < a.robot_id:
                a.phase, a.heading_vote = Phase.GOTO, math.nan
                return join(a, p, peers)
        err = wrap(a.heading_vote - p.yaw)
        if abs(err) > 0.5 * prm.align_tolerance:
            return Wish(0.0, turn(a, err))  # the seed faces the heading the chain will drive
    if a.call is not None and joiners(a, peers):
        a.last_joiner = p.t
    size = len(a.book.component(peers))
    waited = p.t - a.last_joiner if math.isfinite(a.last_joiner) else 0.0
    # a ramp needs its force budget: the hinged chain waits for all ramp_chain_length members
    enough, least = (prm.ramp_chain_length, prm.ramp_chain_length) if a.hinged else (prm.chain_length, prm.chain_min)
    if size >= enough or (size >= least and waited > prm.join_wait):
        a.phase, a.cross_start = Phase.CROSS, p.t
        return cross(a, p, peers)
    # a member that hears the chain moving goes with it, if the chain is one that sets off (a joiner
    # bumping a pair is not a chain driving off: a pair set off that way over real processes)
    for rid in (a.links if size >= least else ()):
        n = peers.get(rid)
        if n is not None and getattr(n, "layer", 0) == Layer.ASSEMBLY and math.hypot(n.vx, n.vy) > 0.08:
            a.phase, a.cross_start = Phase.CROSS, p.t
            return cross(a, p, peers)
    return Wish(0.0, 0.0)


def cross(a: SelfAssembly, p: Perception, peers: Peers) -> Wish:
    """CROSS: drive the agreed heading until the rear-most member is past the line; back off a stall."""
    prm, c = a.params, a.call
    update_vote(a, p, peers)
    comp = a.book.component(peers)
    if a.hinged and len(comp) > a.cross_size:
        # a hinged chain held on a ramp keeps its height and stands, so joiners dock at its tail as at a
        # waiting chain: each is force it lacked, and the crossing clock restarts. In the harness a chain of
        # 8 held below the crest took a ninth on at 36 s and gave up at 40 s, on the ramp (slope_group seed 4)
        if a.cross_size:
            a.cross_start = p.t
        a.cross_size = len(comp)
    h = a.heading_vote if math.isfinite(a.heading_vote) else p.yaw
    ux, uy = math.cos(h), math.sin(h)
    pos = [(p.x, p.y)] + [(peers[r].x, peers[r].y) for r in comp if r in peers]
    rear = min(x * ux + y * uy for x, y in pos)
    # past the call point by pass_margin (a gap), or by ramp_pass (a ramp: over its crest before letting go)
    beyond = (prm.ramp_pass if c.hinged else prm.pass_margin) if c is not None else 0.0
    line = (c.mx * ux + c.my * uy + a.meet_distance(c.hinged) + beyond) if c is not None else -math.inf
    a.across = rear >= line
    backing = p.t < a.back_until
    if rear >= line or not a.links or (a.giving_up and not backing):
        a.phase, a.giving_up, a.cross_size = Phase.RELEASE, False, 0
        return Wish(0.0, 0.0)
    if not backing and p.t - a.cross_start > prm.cross_timeout:
        # give up: first back the whole chain off the trench (detaching over it drops the lead in)
        a.giving_up, a.back_until, backing = True, p.t + prm.back_time, True
    elif (not backing and not a.hinged and p.t - a.cross_start > 2.0 * prm.stuck_time
          and p.t - a.back_until > prm.stuck_time and a.detect.stalled(p)):
        # stalled (the lead against the far lip): every member sees the same stall, all back off together.
        # Only once a whole stuck_time window lies after the last back-off: a window that spans the turn
        # from reversing to driving on nets no progress, and backing off again then walked the chain
        # away from the trench a back-off at a time. A hinged chain on a ramp keeps pushing: backing down
        # gives away height it has no spare force to win back
        a.back_until, backing = p.t + prm.back_time, True
    # a rigid chain cannot turn on its wheels: drive along its axis, only trimming the heading;
    # a member that docked at the head faces backwards and drives in reverse
    sign = 1.0 if math.cos(wrap(h - p.yaw)) >= 0 else -1.0
    axis = h if sign > 0 else wrap(h + math.pi)
    omega = max(-0.3, min(0.3, prm.k_heading * wrap(axis - p.yaw)))
    return Wish((-sign if backing else sign) * prm.chain_speed, omega)


def release(a: SelfAssembly, p: Perception, peers: Peers) -> Wish | None:
    """RELEASE: ask the world to detach every link; then DONE (across) or IDLE (the chain gave up)."""
    for other in sorted(a.links):
        a.book.request(p.t, other, False, a.params.link_retry)
    if a.links:
        return Wish(0.0, 0.0)
    crossed_heading = a.heading_vote
    a.phase, a.heading_vote = Phase.DONE, math.nan
    a.detect.track.clear()
    if a.call is not None and a.across:
        a.served[a.call.origin] = (a.call.mx, a.call.my)
        a.crossed_heading = crossed_heading
    elif not a.across:
        a.phase = Phase.IDLE  # the chain gave up short of the line: free to call or join again
    a.call, a.calling, a.across = None, False, False
    return None


STEPS = {Phase.GOTO: join, Phase.DOCK: join, Phase.MEMBER: member, Phase.CROSS: cross, Phase.RELEASE: release}


# -- pieces --------------------------------------------------------------------------------------------
def update_vote(a: SelfAssembly, p: Perception, peers: Peers) -> None:
    """The heading consensus among linked members, pulled by each member's own idea of the way across."""
    linked = [getattr(peers[r], "heading_vote", math.nan) for r in a.links if r in peers]
    # while driving only the call's crossing direction still pulls (the members that know it share it);
    # the noisy light slope is left out so that the chain converges and does not drift off the normal
    if a.phase is Phase.CROSS:
        own = a.call.crossing if a.call is not None else math.nan
    else:
        own = a.own_heading(p)
    a.heading_vote = vote(a.heading_vote, p.yaw, linked, own, a.params.vote_self)


def turn(a: SelfAssembly, err: float) -> float:
    return clamp(a.params.k_heading * err, a.params.max_omega)


def goto(a: SelfAssembly, p: Perception, x: float, y: float, speed: float) -> Wish:
    dx, dy = x - p.x, y - p.y
    d = math.hypot(dx, dy)
    if d < 1e-6:
        return Wish(0.0, 0.0)
    err = wrap(math.atan2(dy, dx) - p.yaw)
    v = min(speed, 1.0 * d) * max(math.cos(err), 0.0) if abs(err) < 1.2 else 0.0
    return Wish(v, turn(a, err))
