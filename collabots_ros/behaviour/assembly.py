"""Layer 5: self-assembly into a chain to cross terrain too difficult for one robot (a gap).

Paper: "If the terrain proves too difficult for a single robot, the group should self-assemble into a
larger entity and collectively navigate to the target." Local rules only, no leader chosen by anyone:

1. Detection: a robot that was travelling, then makes no progress for `stuck_time` while no heard
   robot blocks it, is stopped by the terrain. It chirps ASSEMBLE with a meeting point M
   `meet_back` behind itself (opposite its heading) and stays where it is (in a trench it cannot leave).
2. Joining: a robot that hears a call goes to M. With no chain member heard near M it seeds a chain
   there (facing its light-slope heading). Otherwise it queues behind the chain's tail (the member
   farthest back along the chain's heading: members advertise `heading_vote` and `links`), aligns,
   drives into contact and asks for a link (`link_requests`); the world refuses unless in contact.
3. Collective motion: linked members keep averaging heading votes with their linked neighbours
   (circular mean, plus a little of their own light slope), and set off together when the chain has
   `chain_length` members, or `chain_min` and no joiner was heard for `join_wait`. They drive the
   agreed heading until the rear-most member is `pass_margin` past the call point, then detach.

Pure: no rclpy, no pybullet. The robot node feeds Perception/Memory (neighbours as AssemblyNeighbour,
i.e. RobotState with `links` and `heading_vote`), sends `outbox` chirps and `link_requests` to
/world/link, reports each answer with `link_result`, and publishes `advertised()` in RobotState.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, fields
from enum import Enum

import numpy as np

from collabots_ros.behaviour.layers import Memory, Wish
from collabots_ros.behaviour.perception import ChirpHeard, ChirpKind, ChirpOut, Layer, Neighbour, Perception
from collabots_ros.behaviour.perimeter import wrap

__all__ = ["AssemblyParams", "AssemblyNeighbour", "LightSlope", "Phase", "SelfAssembly", "circular_mean"]


@dataclass(frozen=True)
class AssemblyParams:
    robot_radius: float = 0.08  # m
    max_omega: float = 1.5  # rad/s
    k_heading: float = 2.0  # omega = k_heading * heading error
    travel_speed: float = 0.2  # m/s to the meeting point
    chain_speed: float = 0.2  # m/s of the linked chain
    dock_speed: float = 0.06  # m/s for the last centimetres into contact
    stuck_time: float = 1.5  # s without progress => blocked
    stuck_progress: float = 0.04  # m; displacement over stuck_time below this is "no progress"
    moving_progress: float = 0.15  # m over the stuck_time before: the robot was travelling
    block_clearance: float = 0.25  # m; a heard robot this close (centre) explains being blocked
    meet_back: float = 1.4  # m behind the caller (against its heading) to meet: room for a chain grown at its head
    arrive_radius: float = 0.08  # m; at the seed / staging point
    chain_reach: float = 1.5  # m from M within which heard members belong to this call's chain
    dock_standoff: float = 0.25  # m behind the dock point where a joiner lines up
    queue_spacing: float = 0.3  # m between joiners waiting behind the staging point
    contact_range: float = 0.19  # m; the world's 2 r + attach tolerance
    align_tolerance: float = 0.08  # rad before driving into contact
    chain_length: int = 5  # members at which the chain sets off at once
    chain_min: int = 3  # members enough to set off when no joiner is heard
    join_wait: float = 6.0  # s without a heard joiner before a chain of chain_min sets off
    vote_self: float = 0.2  # weight of the own light-slope heading in the vote update
    pass_margin: float = 0.45  # m the rear-most member must get past the call point
    cross_timeout: float = 40.0  # s of collective drive before giving up (backing off the trench, then detaching)
    back_time: float = 2.0  # s a stalled chain reverses before it tries again, or before it detaches on giving up
    chirp_period: float = 1.0  # s between the caller's ASSEMBLE chirps
    call_duration: float = 120.0  # s the caller keeps chirping
    link_retry: float = 1.0  # s between link requests to the same robot
    link_ttl: float = 2.0  # s a linked neighbour may stay silent before the link is dropped
    heading_window: float = 6.0  # s of (position, light) samples behind the light-slope heading
    cliff_drop: float = 0.02  # m; a cliff reading above this is a drop ahead (the floor's roughness is mm)

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ValueError(f"AssemblyParams.{f.name}: must be a finite number >= 0 (got {v!r})")
        for name in ("robot_radius", "stuck_time", "contact_range", "chain_speed", "dock_speed", "heading_window"):
            if getattr(self, name) <= 0:
                raise ValueError(f"AssemblyParams.{name}: must be > 0 (got {getattr(self, name)!r})")
        if int(self.chain_min) != self.chain_min or self.chain_min < 2:
            raise ValueError(f"AssemblyParams.chain_min: must be an integer >= 2 (got {self.chain_min!r})")
        if int(self.chain_length) != self.chain_length or self.chain_length < self.chain_min:
            raise ValueError(f"AssemblyParams.chain_length: must be an integer >= chain_min (got {self.chain_length!r})")
        if self.contact_range <= 2 * self.robot_radius:
            raise ValueError(f"AssemblyParams.contact_range: must be > 2*robot_radius (got {self.contact_range!r})")


AssemblyNeighbour = Neighbour  # a heard RobotState; Neighbour carries `links` and `heading_vote`


def circular_mean(angles: list[float], weights: list[float] | None = None) -> float:
    """arg(sum w_k e^{i a_k}); nan for no angles or a zero resultant."""
    if not angles:
        return math.nan
    w = np.ones(len(angles)) if weights is None else np.asarray(weights, dtype=float)
    a = np.asarray(angles, dtype=float)
    s, c = float(np.sum(w * np.sin(a))), float(np.sum(w * np.cos(a)))
    return math.nan if math.hypot(s, c) < 1e-12 else math.atan2(s, c)


@dataclass
class LightSlope:
    """Light gradient from own and heard (x, y, light) samples: ridge least squares over a window.

    L(p) ~ a + g . (p - p_mean): g = (X^T X + lambda I)^-1 X^T (L - L_mean). Neighbours' readings
    (RobotState.fitness) give the baseline a lone straight run lacks.
    """

    window: float = 6.0  # s
    ridge: float = 0.05  # m^2: damps directions with no spread
    min_samples: int = 8
    samples: deque = field(default_factory=deque)

    def add(self, t: float, x: float, y: float, light: float) -> None:
        if all(math.isfinite(v) for v in (t, x, y, light)):
            self.samples.append((t, x, y, light))

    def gradient(self, now: float) -> np.ndarray | None:
        while self.samples and now - self.samples[0][0] > self.window:
            self.samples.popleft()
        if len(self.samples) < self.min_samples:
            return None
        s = np.asarray(self.samples)
        xy = s[:, 1:3] - s[:, 1:3].mean(axis=0)
        dl = s[:, 3] - s[:, 3].mean()
        return np.linalg.solve(xy.T @ xy + self.ridge * np.eye(2), xy.T @ dl)

    def heading(self, now: float) -> float:
        g = self.gradient(now)
        return math.nan if g is None or float(np.hypot(*g)) < 1e-9 else math.atan2(g[1], g[0])


class Phase(Enum):
    IDLE = "idle"  # not assembling; lower layers drive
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


class SelfAssembly:
    """Layer 5 behaviour (Behaviour protocol: `.layer`, `.propose(p, m)`) with its state machine."""

    layer = int(Layer.ASSEMBLY)

    def __init__(self, robot_id: int, params: AssemblyParams | None = None) -> None:
        self.robot_id = int(robot_id)
        self.params = params if params is not None else AssemblyParams()
        self.phase = Phase.IDLE
        self.call: Call | None = None
        self.served: set[int] = set()  # origins whose call this robot has already answered by crossing
        self.links: set[int] = set()
        self.link_requests: list[tuple[int, bool]] = []  # (other_id, attach) to send this tick
        self.outbox: list[ChirpOut] = []  # own ASSEMBLE chirps to send this tick
        self.heading_vote = math.nan
        self.slope = LightSlope(window=self.params.heading_window)
        self.track: deque = deque()  # (t, x, y) odometry history for the stuck test
        self.wished: deque = deque()  # (t, v) this layer's own forward wishes while travelling
        self.seq = 0
        self.last_chirp = -math.inf
        self.called_at = math.nan
        self.last_joiner = math.nan
        self.cross_start = math.nan
        self.dock_target: int | None = None
        self._dock_heading = math.nan
        self._requested: dict[tuple[int, bool], float] = {}
        self._link_heard: dict[int, float] = {}
        self._links_seen: set[int] = set()
        self.calling = False  # this robot's own call is out (it chirps while it is not yet crossing)
        self._drop_since = math.nan  # sim time the cliff sensor started reading a drop ahead
        self._across = False  # the chain's rear-most member got past the line (the crossing succeeded)
        self._back_until = -math.inf  # sim time until which the chain reverses (stalled, or giving up)
        self._giving_up = False

    # -- the robot node's side -----------------------------------------------------------------
    @property
    def unprotected(self) -> bool:
        """Docking and the linked chain touch other robots on purpose: the protection filter must not stop them."""
        return self.phase in (Phase.DOCK, Phase.MEMBER, Phase.CROSS, Phase.RELEASE)

    def advertised(self) -> tuple[tuple[int, ...], float]:
        """RobotState fields: links (sorted ids) and heading_vote (nan unless a chain member)."""
        return tuple(sorted(self.links)), float(self.heading_vote)

    def link_result(self, other: int, attach: bool, ok: bool) -> None:
        """The world's answer to a link request (World.attach/detach or the /world/link service)."""
        other = int(other)
        if attach and ok:
            self.links.add(other)
            self._link_heard[other] = math.inf  # fresh until the neighbour has been heard once
            if self.phase is Phase.DOCK:
                self.phase, self.heading_vote = Phase.MEMBER, self._dock_heading
        elif not attach:
            self.links.discard(other)  # released, or there was no link to release

    # -- Behaviour protocol ----------------------------------------------------------------------
    def propose(self, p: Perception, m: Memory) -> Wish | None:
        wish = self._propose(p, m)
        if self.phase is Phase.GOTO and wish is not None:
            self.wished.append((p.t, wish.v))
            while self.wished and p.t - self.wished[0][0] > 2.0 * self.params.stuck_time:
                self.wished.popleft()
        else:
            self.wished.clear()
        return wish

    def _propose(self, p: Perception, m: Memory) -> Wish | None:
        prm = self.params
        self.link_requests, self.outbox = [], []
        peers = {n.robot_id: n for n in m.neighbours if n.robot_id != self.robot_id}
        self._sense(p, peers)
        self._sync_links(p, peers)
        self._hear_calls(p)
        drop = p.cliff > prm.cliff_drop  # nan (no cliff sensor) compares False
        if not drop:
            self._drop_since = math.nan
        elif not math.isfinite(self._drop_since):
            self._drop_since = p.t
        if self.phase is Phase.IDLE:
            if self._at_cliff(p):
                self._become_caller(p, stranded=False)
            elif not math.isfinite(p.cliff) and self._blocked(p, peers, m):
                self._become_caller(p, stranded=True)
            elif self.call is not None:
                self.phase = Phase.GOTO
        self._caller(p)
        wish = None if self.phase in (Phase.CALLER, Phase.STUCK) else self._phase_wish(p, peers, m)
        if drop and self.phase not in (Phase.MEMBER, Phase.CROSS, Phase.RELEASE):
            # the cliff guard: never drive over a drop on one's own wheels (turning in place is safe)
            return Wish(0.0, 0.0 if wish is None else wish.omega)
        return wish

    def _phase_wish(self, p: Perception, peers: dict[int, Neighbour], m: Memory) -> Wish | None:
        if (self.phase is Phase.GOTO and not math.isfinite(p.cliff) and self._pushing(p)
                and self._blocked(p, peers, m, travelled=False)):
            self.phase = Phase.STUCK  # e.g. fell into the trench before the call arrived
            return None
        if self.phase in (Phase.GOTO, Phase.DOCK):
            return self._join(p, peers)
        if self.phase is Phase.MEMBER:
            return self._member(p, peers)
        if self.phase is Phase.CROSS:
            return self._cross(p, peers)
        if self.phase is Phase.RELEASE:
            for other in sorted(self.links):
                self._request(p.t, other, False)
            if not self.links:
                self.phase, self.heading_vote, self.track = Phase.DONE, math.nan, deque()
                if self.call is not None and self._across:
                    self.served.add(self.call.origin)
                elif not self._across:
                    self.phase = Phase.IDLE  # the chain gave up short of the line: free to call or join again
                self.call, self.calling, self._across = None, False, False
                return None
            return Wish(0.0, 0.0)
        return None  # IDLE, DONE

    # -- sensing -----------------------------------------------------------------------------------
    def _sense(self, p: Perception, peers: dict[int, Neighbour]) -> None:
        self.slope.add(p.t, p.x, p.y, p.light)
        for n in peers.values():
            if (n.robot_id, n.stamp) not in getattr(self, "_seen_samples", set()):
                # a RobotState's fitness is its reading at (best_x, best_y) when it names them (the robot
                # node's PSO best), else at its own position (the harness)
                bx, by = (n.best_x, n.best_y) if math.isfinite(n.best_x) and math.isfinite(n.best_y) else (n.x, n.y)
                self.slope.add(n.stamp, bx, by, n.fitness)
        self._seen_samples = {(n.robot_id, n.stamp) for n in peers.values()}
        self.track.append((p.t, p.x, p.y))
        while self.track and p.t - self.track[0][0] > 2.0 * self.params.stuck_time + 0.2:
            self.track.popleft()

    def _sync_links(self, p: Perception, peers: dict[int, Neighbour]) -> None:
        """Links made or released by the other side, and links to robots that went silent."""
        for rid, n in peers.items():
            theirs = set(getattr(n, "links", ()))
            if self.robot_id in theirs and rid not in self.links and rid not in self._links_seen:
                self.links.add(rid)  # it docked onto me
            if rid in self.links:
                self._link_heard[rid] = p.t
                if self.robot_id not in theirs and rid in self._links_seen:
                    self.links.discard(rid)  # it released me (after having listed me once)
            if self.robot_id in theirs:
                self._links_seen.add(rid)
            else:
                self._links_seen.discard(rid)
        for rid in list(self.links):
            last = self._link_heard.get(rid, p.t)
            if rid not in peers and math.isfinite(last) and p.t - last > self.params.link_ttl:
                self.links.discard(rid)  # gone (removed or out of range): free to go on
                self.link_requests.append((rid, False))
            elif rid not in peers and not math.isfinite(last):
                self._link_heard[rid] = p.t

    def _hear_calls(self, p: Perception) -> None:
        for c in p.chirps:
            if c.kind != ChirpKind.ASSEMBLE or c.origin == self.robot_id or c.origin in self.served:
                continue
            if not (math.isfinite(c.target_x) and math.isfinite(c.target_y)):
                continue
            if self.phase in (Phase.CALLER, Phase.STUCK):
                continue
            if self.phase is Phase.DONE:
                self.phase = Phase.IDLE  # a new call, not the one this robot crossed for
            committed = bool(self.links) or self.phase in (Phase.CROSS, Phase.RELEASE)
            if self.call is None or (c.origin < self.call.origin and not committed):
                if self.call is not None and self.phase is Phase.MEMBER:
                    self.phase, self.heading_vote = Phase.GOTO, math.nan  # an unlinked seed moves over
                self.calling = False  # a lower origin's call wins over my own
                self.call = Call(c.origin, c.target_x, c.target_y, p.t)  # the lowest origin wins
            elif c.origin == self.call.origin:
                self.call.heard = p.t
            if c.origin == self.call.origin and not math.isfinite(self.call.crossing) and c.hops == 0:
                # the caller meets its helpers on the line M -> lip, so M -> caller is the crossing direction
                d = math.hypot(c.x - c.target_x, c.y - c.target_y)
                if d > 0.5 * self.params.meet_back:
                    self.call.crossing = math.atan2(c.y - c.target_y, c.x - c.target_x)

    def _pushing(self, p: Perception) -> bool:
        """This layer wished to drive forward on every tick of the last 2 stuck_time (not turning in place)."""
        horizon = p.t - 2.0 * self.params.stuck_time
        return bool(self.wished) and self.wished[0][0] <= horizon + 0.15 and all(v > 0.0 for _, v in self.wished)

    def _blocked(self, p: Perception, peers: dict[int, Neighbour], m: Memory, travelled: bool = True) -> bool:
        """No progress for stuck_time (after travelling, if `travelled`), and no heard robot to explain it."""
        prm = self.params
        if p.on_target or m.target is not None or not self.track:
            return False
        t0 = p.t - prm.stuck_time
        if self.track[0][0] > t0 - prm.stuck_time + 0.05:
            return False  # not enough history yet
        def at(t: float) -> tuple[float, float]:
            k = min(range(len(self.track)), key=lambda i: abs(self.track[i][0] - t))
            return self.track[k][1], self.track[k][2]
        a, b = at(t0 - prm.stuck_time), at(t0)
        recent = math.hypot(p.x - b[0], p.y - b[1])
        before = math.hypot(b[0] - a[0], b[1] - a[1])
        if recent >= prm.stuck_progress or (travelled and before < prm.moving_progress):
            return False
        return all(math.hypot(n.x - p.x, n.y - p.y) > prm.block_clearance for n in peers.values())

    # -- phases ------------------------------------------------------------------------------------
    def _at_cliff(self, p: Perception) -> bool:
        """Blocked at a lip: the cliff sensor read a drop for stuck_time, the robot made no progress meanwhile,
        and the light lies ahead (own light slope, when known). The cliff guard is what holds it there."""
        prm = self.params
        if p.on_target or not math.isfinite(self._drop_since) or p.t - self._drop_since < prm.stuck_time:
            return False
        old = [(x, y) for t, x, y in self.track if t <= p.t - prm.stuck_time]
        if not old or math.hypot(p.x - old[-1][0], p.y - old[-1][1]) >= prm.stuck_progress:
            return False
        h = self.slope.heading(p.t)
        return not math.isfinite(h) or math.cos(wrap(h - p.yaw)) > 0.0

    def _become_caller(self, p: Perception, stranded: bool) -> None:
        """stranded: stopped by the terrain itself (fell in): it stays and only chirps. Otherwise (held at
        a lip by its cliff sensor) it calls and then answers its own call like any joiner."""
        prm = self.params
        self.called_at, self.calling = p.t, True
        self.phase = Phase.CALLER if stranded else Phase.GOTO
        # meet behind me, against my heading: the hazard lies ahead
        mx, my = p.x - prm.meet_back * math.cos(p.yaw), p.y - prm.meet_back * math.sin(p.yaw)
        self.call = Call(self.robot_id, mx, my, p.t, crossing=p.yaw)

    def _caller(self, p: Perception) -> None:
        """Chirp the own call every chirp_period while it is out and the chain has not left."""
        prm, c = self.params, self.call
        if not self.calling or c is None or c.origin != self.robot_id:
            self.calling = False
            return
        if self.phase in (Phase.CROSS, Phase.RELEASE, Phase.DONE):
            return
        if p.t - self.called_at <= prm.call_duration and p.t - self.last_chirp >= prm.chirp_period:
            self.last_chirp, self.seq = p.t, self.seq + 1
            self.outbox.append(ChirpOut(kind=int(ChirpKind.ASSEMBLE), origin=self.robot_id, target_x=c.mx,
                                        target_y=c.my, target_radius=0.0, strength=1.0, hops=0, seq=self.seq))

    def _members(self, peers: dict[int, Neighbour]) -> list[Neighbour]:
        c = self.call
        assert c is not None
        return [n for n in peers.values()
                if math.isfinite(getattr(n, "heading_vote", math.nan))
                and math.hypot(n.x - c.mx, n.y - c.my) <= self.params.chain_reach]

    def _joiners(self, peers: dict[int, Neighbour]) -> list[Neighbour]:
        """Heard robots answering this call: layer 5, not members (callers and stuck robots do not speak)."""
        c, prm = self.call, self.params
        assert c is not None
        return [n for n in peers.values()
                if n.layer == Layer.ASSEMBLY and not math.isfinite(getattr(n, "heading_vote", math.nan))
                and not getattr(n, "links", ())
                and math.hypot(n.x - c.mx, n.y - c.my) <= prm.chain_reach]

    def _join(self, p: Perception, peers: dict[int, Neighbour]) -> Wish:
        prm, c = self.params, self.call
        assert c is not None
        members = self._members(peers)
        if not members:  # no chain here yet: seed one at M
            self.dock_target = None
            if math.hypot(c.mx - p.x, c.my - p.y) <= prm.arrive_radius:
                h = self._own_heading(p)
                self.heading_vote = p.yaw if not math.isfinite(h) else h
                self.phase, self.last_joiner = Phase.MEMBER, p.t
                return Wish(0.0, 0.0)
            self.phase = Phase.GOTO
            return self._goto(p, c.mx, c.my, prm.travel_speed)
        heading = circular_mean([n.heading_vote for n in members])
        ux, uy = math.cos(heading), math.sin(heading)
        if any(math.hypot(n.vx, n.vy) > 0.05 for n in members):
            return Wish(0.0, 0.0)  # the chain has left: wait clear of its path, then seed a new one at M
        # dock at the nearer end of the chain (members advertise positions and the chain's heading),
        # lined up on its axis, facing it: sigma = +1 the head, -1 the tail
        proj = [n.x * ux + n.y * uy for n in members]
        mid = 0.5 * (max(proj) + min(proj))
        sigma = 1.0 if p.x * ux + p.y * uy > mid else -1.0
        end = max(members, key=lambda n: sigma * (n.x * ux + n.y * uy))
        gap = 2 * prm.robot_radius + 0.005
        dx, dy = end.x + sigma * gap * ux, end.y + sigma * gap * uy  # dock point: touching the end
        sx, sy = dx + sigma * prm.dock_standoff * ux, dy + sigma * prm.dock_standoff * uy
        face = heading if sigma < 0 else wrap(heading + math.pi)
        rank = sum(1 for n in self._joiners(peers)
                   if math.hypot(n.x - sx, n.y - sy) < math.hypot(p.x - sx, p.y - sy))
        if self.phase is Phase.DOCK and self.dock_target == end.robot_id:
            self._dock_heading = heading
            err = wrap(face - p.yaw)
            d = math.hypot(end.x - p.x, end.y - p.y)
            if abs(err) > prm.align_tolerance and d > prm.contact_range:
                return Wish(0.0, self._turn(err))
            if d <= prm.contact_range - 0.01:
                if abs(err) > 2.0 * prm.align_tolerance:
                    # a crooked link makes a chain that drives crabwise and twists: back off and retry
                    return Wish(-prm.dock_speed, self._turn(err))
                self._request(p.t, end.robot_id, True)
                return Wish(0.0, 0.0)
            # drive at the dock point along the axis: correct the sideways offset through the heading, less
            # and less near contact, so the joiner arrives square to the end
            lat = -(p.x - dx) * math.sin(face) + (p.y - dy) * math.cos(face)
            fade = max(0.0, min(1.0, (d - prm.contact_range) / 0.1))
            want = face - fade * max(-0.25, min(0.25, 3.0 * lat))
            return Wish(prm.dock_speed, self._turn(wrap(want - p.yaw)))
        # later joiners wait beside the staging point (on their own side), out of the docking corridor
        side = 1.0 if -(p.x - sx) * uy + (p.y - sy) * ux >= 0 else -1.0
        qx, qy = sx - side * rank * prm.queue_spacing * uy, sy + side * rank * prm.queue_spacing * ux
        if rank == 0 and math.hypot(sx - p.x, sy - p.y) <= prm.arrive_radius:
            self.phase, self.dock_target = Phase.DOCK, end.robot_id
            return Wish(0.0, self._turn(wrap(face - p.yaw)))
        self.phase = Phase.GOTO
        return self._goto(p, qx, qy, prm.travel_speed)

    def _member(self, p: Perception, peers: dict[int, Neighbour]) -> Wish:
        prm = self.params
        self._vote(p, peers)
        if not self.links and self.call is not None:
            # an unlinked seed yields to a lower-id seed nearby (two arrived at once)
            for n in self._members(peers):
                if not getattr(n, "links", ()) and n.robot_id < self.robot_id:
                    self.phase, self.heading_vote = Phase.GOTO, math.nan
                    return self._join(p, peers)
            err = wrap(self.heading_vote - p.yaw)
            if abs(err) > 0.5 * prm.align_tolerance:
                return Wish(0.0, self._turn(err))  # the seed faces the heading the chain will drive
        if self.call is not None and self._joiners(peers):
            self.last_joiner = p.t
        size = len(self._component(peers))
        waited = p.t - self.last_joiner if math.isfinite(self.last_joiner) else 0.0
        if size >= prm.chain_length or (size >= prm.chain_min and waited > prm.join_wait):
            self.phase, self.cross_start = Phase.CROSS, p.t
            return self._cross(p, peers)
        # a member that hears the chain moving goes with it
        for rid in self.links:
            n = peers.get(rid)
            if n is not None and getattr(n, "layer", 0) == Layer.ASSEMBLY and math.hypot(n.vx, n.vy) > 0.08:
                self.phase, self.cross_start = Phase.CROSS, p.t
                return self._cross(p, peers)
        return Wish(0.0, 0.0)

    def _cross(self, p: Perception, peers: dict[int, Neighbour]) -> Wish:
        prm, c = self.params, self.call
        self._vote(p, peers)
        comp = self._component(peers)
        h = self.heading_vote if math.isfinite(self.heading_vote) else p.yaw
        ux, uy = math.cos(h), math.sin(h)
        pos = [(p.x, p.y)] + [(peers[r].x, peers[r].y) for r in comp if r in peers]
        rear = min(x * ux + y * uy for x, y in pos)
        line = (c.mx * ux + c.my * uy + prm.meet_back + prm.pass_margin) if c is not None else -math.inf
        self._across = rear >= line
        backing = p.t < self._back_until
        if rear >= line or not self.links or (self._giving_up and not backing):
            self.phase, self._giving_up = Phase.RELEASE, False
            return Wish(0.0, 0.0)
        if not backing and p.t - self.cross_start > prm.cross_timeout:
            # give up: first back the whole chain off the trench (detaching over it drops the lead in)
            self._giving_up, self._back_until, backing = True, p.t + prm.back_time, True
        elif not backing and p.t - self.cross_start > 2.0 * prm.stuck_time:
            old = [(x, y) for t, x, y in self.track if t <= p.t - prm.stuck_time]
            if old and math.hypot(p.x - old[-1][0], p.y - old[-1][1]) < prm.stuck_progress:
                # stalled (the lead against the far lip): every member sees the same stall, all back off together
                self._back_until, backing = p.t + prm.back_time, True
        # a rigid chain cannot turn on its wheels: drive along its axis, only trimming the heading;
        # a member that docked at the head faces backwards and drives in reverse
        sign = 1.0 if math.cos(wrap(h - p.yaw)) >= 0 else -1.0
        axis = h if sign > 0 else wrap(h + math.pi)
        omega = max(-0.3, min(0.3, prm.k_heading * wrap(axis - p.yaw)))
        return Wish((-sign if backing else sign) * prm.chain_speed, omega)

    # -- pieces ------------------------------------------------------------------------------------
    def _vote(self, p: Perception, peers: dict[int, Neighbour]) -> None:
        """h_i <- arg( e^{i h_i} + sum_{j linked} e^{i h_j} + vote_self e^{i slope_i} ): local consensus."""
        angles, weights = [self.heading_vote if math.isfinite(self.heading_vote) else p.yaw], [1.0]
        for rid in self.links:
            n = peers.get(rid)
            hv = getattr(n, "heading_vote", math.nan) if n is not None else math.nan
            if math.isfinite(hv):
                angles.append(hv)
                weights.append(1.0)
        own = self._own_heading(p)
        if math.isfinite(own) and self.phase is not Phase.CROSS:
            angles.append(own)
            weights.append(self.params.vote_self)
        h = circular_mean(angles, weights)
        self.heading_vote = h if math.isfinite(h) else p.yaw

    def _own_heading(self, p: Perception) -> float:
        """The way across as this robot knows it: the call's crossing direction, else its light slope."""
        c = self.call
        if c is not None and math.isfinite(c.crossing):
            return c.crossing
        return self.slope.heading(p.t)

    def _component(self, peers: dict[int, Neighbour]) -> set[int]:
        """Ids linked to me directly or through heard neighbours' advertised links (me included)."""
        seen, todo = {self.robot_id}, list(self.links)
        while todo:
            r = todo.pop()
            if r in seen:
                continue
            seen.add(r)
            n = peers.get(r)
            if n is not None:
                todo.extend(x for x in getattr(n, "links", ()) if x not in seen)
        return seen

    def _request(self, t: float, other: int, attach: bool) -> None:
        key = (int(other), bool(attach))
        if t - self._requested.get(key, -math.inf) >= self.params.link_retry:
            self._requested[key] = t
            self.link_requests.append(key)

    def _turn(self, err: float) -> float:
        return max(-self.params.max_omega, min(self.params.max_omega, self.params.k_heading * err))

    def _goto(self, p: Perception, x: float, y: float, speed: float) -> Wish:
        dx, dy = x - p.x, y - p.y
        d = math.hypot(dx, dy)
        if d < 1e-6:
            return Wish(0.0, 0.0)
        err = wrap(math.atan2(dy, dx) - p.yaw)
        v = min(speed, 1.0 * d) * max(math.cos(err), 0.0) if abs(err) < 1.2 else 0.0
        return Wish(v, self._turn(err))


def assemble_calls(chirps: list[ChirpHeard]) -> list[ChirpHeard]:
    """The ASSEMBLE chirps among those heard (what ChirpRelay.assemble_calls keeps)."""
    return [c for c in chirps if c.kind == ChirpKind.ASSEMBLE]
