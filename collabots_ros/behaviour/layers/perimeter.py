"""Layer 4, perimeter formation: the finder's two-chord probe of the target disc, and the ring rule.

The finder has only a ground sensor and odometry. It drives a chord straight across the disc
(entry P1, exit P2), returns to the chord midpoint M and drives along the chord's normal until it
leaves the disc at A, then back through M until it leaves at B. The perpendicular bisector of a
chord passes through the centre, so A-B is a diameter:
    C = (A + B) / 2,   r = |A - B| / 2
Neither the radius nor the side of the centre has to be known in advance. (One normal leg would
do, c = (s^2 - (L/2)^2) / (2 s) with s = |A - M|, but it is ill-conditioned when s is small.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from collabots_ros.behaviour.chirp import TargetEstimate
from collabots_ros.behaviour.layers.shared import Memory, blocking_body
from collabots_ros.behaviour.layers.steering import TWO_PI, Wish, ring_radius, steer, steer_heading, wrap
from collabots_ros.behaviour.params import BehaviourError, BehaviourParams
from collabots_ros.behaviour.perception import Layer, Perception


def diameter_estimate(a: tuple[float, float], b: tuple[float, float]) -> tuple[float, float, float]:
    """Disc (cx, cy, r) from the two boundary points of a diameter: C = (A + B) / 2, r = |A - B| / 2."""
    r = 0.5 * math.hypot(b[0] - a[0], b[1] - a[1])
    if r <= 0.0:
        raise BehaviourError("diameter_estimate: the two boundary points coincide")
    return 0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), r


def offset_chord_estimate(
    a: tuple[float, float], b: tuple[float, float], m: tuple[float, float], u: tuple[float, float]
) -> tuple[float, float, float]:
    """Disc from a chord AB parallel to the bisector of a first chord (midpoint M, unit direction u).

    The normal leg starts within arrive_tolerance of M, so AB may miss the centre by e along u:
    e = ((A + B)/2 - M) . u,  C = (A + B)/2 - e u,  r = sqrt((|AB|/2)^2 + e^2).
    """
    cx, cy, h = diameter_estimate(a, b)
    e = (cx - m[0]) * u[0] + (cy - m[1]) * u[1]
    return cx - e * u[0], cy - e * u[1], math.hypot(h, e)


def circle_fit(points: list[tuple[float, float]]) -> tuple[float, float, float]:
    """Least-squares circle through boundary points (Kasa): x^2 + y^2 + D x + E y + F = 0.

    ValueError when the points are too few or too bunched to pin a circle down (collinear, < FIT_ARC deg
    of arc seen from their centroid).
    """
    if len(points) < 3:
        raise BehaviourError("circle_fit needs at least 3 points")
    pts = np.asarray(points, dtype=float)
    A = np.column_stack([pts[:, 0], pts[:, 1], np.ones(len(pts))])
    b = -(pts[:, 0] ** 2 + pts[:, 1] ** 2)
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    d, e, f = sol
    cx, cy = -d / 2.0, -e / 2.0
    r2 = cx * cx + cy * cy - f
    if not np.isfinite(r2) or r2 <= 0:
        raise BehaviourError("circle_fit: degenerate points")
    ang = np.sort(np.arctan2(pts[:, 1] - cy, pts[:, 0] - cx))
    gaps = np.diff(np.concatenate([ang, ang[:1] + 2 * math.pi]))
    if 2 * math.pi - gaps.max() < math.radians(FIT_ARC):
        raise BehaviourError("circle_fit: boundary points cover too little of the circle")
    if math.sqrt(r2) < MIN_FIT_RADIUS:
        raise BehaviourError("circle_fit: the points are one noisy spot, not a boundary")
    return float(cx), float(cy), float(math.sqrt(r2))


CROSSING_APART = 0.05  # m; boundary crossings closer than this to the previous one are the same point
FIT_POINTS = 4  # boundary crossings the fallback fit needs
# deg of the boundary the fitted points must cover, seen from the fitted centre (at 120 a prober boxed in by a
# dead robot on the disc crossed at two spots only and never finished; at 60 it finished, 0.08 m off)
FIT_ARC = 60.0
MIN_FIT_RADIUS = 0.1  # m; a fitted disc smaller than a robot's body is a cluster of noisy points, not the target


# m from its exit point a re-entering chord may drive without reading the disc before it aims back at the disc
CHORD_MISS = 0.3


class ProbePhase(IntEnum):
    IDLE = 0
    LEAVE = 1  # retry from inside the disc: drive out to get a boundary point, then turn back
    CHORD = 2  # straight across the disc, entry -> exit
    RETURN = 3  # back to the chord midpoint
    NORMAL = 4  # along the chord normal until the ground sensor turns off (A)
    BACK = 5  # turn round, back through the midpoint until it turns off again (B)
    DONE = 6


@dataclass
class TargetProbe:
    """State machine of the finder's probe; positions are the robot's own odometry.

    A leg that is pushed off its straight line (by avoidance) or times out is retried: from inside
    the disc the robot drives out (LEAVE), turns round and starts a new chord from that exit point.
    """

    probe_timeout: float
    probe_max_chord: float
    # m; a leg deviating more than this from its line is retried. 0.05 retried real bodies forever:
    # 0.1 rad of alignment slack over a 0.3 m leg plus 0.01 m odometry noise is already ~0.04 m
    probe_max_offset: float = 0.08
    arrive_tolerance: float = 0.04  # m; RETURN ends this close to the midpoint (odometry noise 0.01 m)
    phase: ProbePhase = ProbePhase.IDLE
    heading: float = 0.0
    t_start: float = 0.0
    p1: tuple[float, float] = (0.0, 0.0)
    p2: tuple[float, float] = (0.0, 0.0)
    a: tuple[float, float] = (0.0, 0.0)
    entered: bool = False  # the current chord has seen the ground sensor on
    last_off: tuple[float, float] | None = None  # last position with the ground sensor off
    last_on: tuple[float, float] = (0.0, 0.0)  # last position with the ground sensor on
    estimate: tuple[float, float, float] | None = None
    retries: int = 0
    # every boundary crossing seen while probing; after fallback_retries failed legs the disc is fitted
    # to them (circle_fit) instead of retrying forever (bodies pushed off line by avoidance, noise)
    crossings: list[tuple[float, float]] = field(default_factory=list)
    fallback_retries: int = 2
    # rad; a retried chord leaves its exit point this far off the reversed line (alternating sides), so a dead
    # robot on the old line is not driven into again and the crossings spread round the boundary for the fit
    retry_turn: float = 0.6
    blocked_since: float = math.nan  # sim time the current leg's way was first blocked by a body
    _was_on: bool | None = None

    @property
    def active(self) -> bool:
        return ProbePhase.IDLE < self.phase < ProbePhase.DONE

    @property
    def midpoint(self) -> tuple[float, float]:
        return _mid(self.p1, self.p2)

    def start(self, t: float, x: float, y: float, yaw: float) -> None:
        """Ground sensor just turned on: the entry point is between the last off and this on reading."""
        self.phase = ProbePhase.CHORD
        self.t_start = t
        self.heading = yaw
        self.p1 = _mid(self.last_off, (x, y))
        self.last_on = (x, y)
        self.entered = True

    def start_inside(self, t: float, yaw: float) -> None:
        """Already on the disc without a known entry point: drive out first (LEAVE), then chord back."""
        self.phase = ProbePhase.LEAVE
        self.t_start = t
        self.heading = yaw

    def abort(self) -> None:
        self.phase = ProbePhase.IDLE

    def observe(self, x: float, y: float, on_target: bool) -> None:
        """Keep the last off/on positions (entry and exit points lie between two readings)."""
        if self._was_on is not None and on_target != self._was_on:
            other = self.last_off if on_target else self.last_on
            c = _mid(other, (x, y))
            # a robot jittering on the boundary (pressed there by a body) crosses it again and again at one
            # spot: one point, or the fit is a tiny circle round that spot
            if not self.crossings or math.dist(c, self.crossings[-1]) > CROSSING_APART:
                self.crossings.append(c)
        self._was_on = on_target
        if on_target:
            self.last_on = (x, y)
        else:
            self.last_off = (x, y)

    def obstructed(self, t: float, x: float, y: float, on_target: bool, blocked: bool, hold: float) -> None:
        """The current leg's way blocked by a body no neighbour explains (a dead robot on the disc) for `hold`
        s: the leg has failed; the robot turns its back on the body (LEAVE drives away from it) and retries."""
        if not (blocked and self.active):
            self.blocked_since = math.nan
            return
        if math.isnan(self.blocked_since):
            self.blocked_since = t
        elif t - self.blocked_since >= hold:
            self.blocked_since = math.nan
            self._turn_away()
            self._retry(t, x, y, on_target)

    def _turn_away(self) -> None:
        """Reverse the leg's heading, turned 2 retry_turn to alternating sides: away from what held it, and the
        exits (boundary points for the fit) spread."""
        self.heading = wrap(self.heading + math.pi + 2.0 * self.retry_turn * (1 if self.retries % 2 else -1))

    def _retry(self, t: float, x: float, y: float, on_target: bool) -> None:
        self.retries += 1
        self.t_start = t
        # three noisy crossings over a short arc fit a disc 0.1 m off (harness, a dead robot on the disc): four
        if self.retries >= self.fallback_retries and len(self.crossings) >= FIT_POINTS:
            try:
                self.estimate = circle_fit(self.crossings[-12:])
                self.phase = ProbePhase.DONE
                return
            except BehaviourError:
                pass  # not enough of the boundary seen yet: probe on
        self.phase = ProbePhase.LEAVE if on_target else ProbePhase.IDLE

    def _off_line(self, x: float, y: float, ox: float, oy: float) -> bool:
        lateral = -(x - ox) * math.sin(self.heading) + (y - oy) * math.cos(self.heading)
        return abs(lateral) > self.probe_max_offset

    def update(self, t: float, x: float, y: float, on_target: bool) -> tuple[str, float] | None:
        """Advance the probe; returns ('heading', h) or ('goto', 0) to drive, or None when idle/done."""
        if not self.active:
            return None
        prev_on = self.last_on
        self.observe(x, y, on_target)
        if t - self.t_start > self.probe_timeout:
            # a leg that has not ended in probe_timeout s is held by something: turn away from its way, as an
            # obstructed leg does. Retried on the same heading, a finder pressed against a dead robot it could
            # not tell from contact sat at the disc centre for 75 s, the others waiting for its call (runtime)
            self._turn_away()
            self._retry(t, x, y, on_target)
            return self.update(t, x, y, on_target) if self.active else None
        if self.phase == ProbePhase.LEAVE:
            if on_target:
                return ("heading", self.heading)
            self.p1 = _mid(prev_on, (x, y))
            turn = self.retry_turn * (1 if self.retries % 2 else -1) if self.retries else 0.0
            self.heading = wrap(self.heading + math.pi + turn)
            self.phase, self.entered, self.t_start = ProbePhase.CHORD, False, t
        if self.phase == ProbePhase.CHORD:
            if not on_target and not self.entered:
                if math.hypot(x - self.p1[0], y - self.p1[1]) > CHORD_MISS:
                    # the turned chord from a near-tangent exit runs past the disc: aim back at the last point
                    # read on it (seen over real processes: a prober drove on to the arena wall, 1.9 m off,
                    # out of everyone's range, until the timeout)
                    self.heading = math.atan2(self.last_on[1] - y, self.last_on[0] - x)
                return ("heading", self.heading)  # turning round at the boundary before re-entering
            if on_target:
                self.entered = True
                too_long = math.hypot(x - self.p1[0], y - self.p1[1]) > self.probe_max_chord
                if too_long or self._off_line(x, y, *self.p1):
                    self._retry(t, x, y, on_target)
                    return self.update(t, x, y, on_target)
                return ("heading", self.heading)
            self.p2 = _mid(prev_on, (x, y))
            self.phase = ProbePhase.RETURN
        if self.phase == ProbePhase.RETURN:
            mx, my = self.midpoint
            if math.hypot(mx - x, my - y) > self.arrive_tolerance:
                return ("goto", 0.0)
            if not on_target:  # a grazing chord whose midpoint reads off the disc
                self._retry(t, x, y, on_target)
                return None
            self.phase = ProbePhase.NORMAL
            self.heading = wrap(self.heading + 0.5 * math.pi)
        if self.phase == ProbePhase.NORMAL:
            if on_target:
                if self._off_line(x, y, *self.midpoint):
                    self._retry(t, x, y, on_target)
                    return self.update(t, x, y, on_target)
                return ("heading", self.heading)
            self.a = _mid(prev_on, (x, y))
            self.heading = wrap(self.heading + math.pi)
            self.phase, self.entered = ProbePhase.BACK, False
        if self.phase == ProbePhase.BACK:
            if not on_target and not self.entered:
                return ("heading", self.heading)  # turning round at A before re-entering
            if on_target:
                self.entered = True
                if self._off_line(x, y, *self.midpoint):
                    self._retry(t, x, y, on_target)
                    return self.update(t, x, y, on_target)
                return ("heading", self.heading)
            try:
                b = _mid(prev_on, (x, y))
                ux, uy = self.p2[0] - self.p1[0], self.p2[1] - self.p1[1]
                n = math.hypot(ux, uy)
                if n > 1e-6:
                    self.estimate = offset_chord_estimate(self.a, b, self.midpoint, (ux / n, uy / n))
                else:
                    self.estimate = diameter_estimate(self.a, b)
                self.phase = ProbePhase.DONE
            except BehaviourError:
                self._retry(t, x, y, on_target)
            return None
        return None


def _mid(a: tuple[float, float] | None, b: tuple[float, float]) -> tuple[float, float]:
    if a is None:
        return b
    return 0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])


def ring_gaps(theta: float, others: list[float]) -> tuple[float, float]:
    """Angular gaps (ccw, cw) from theta to the nearest other angle on each side (2*pi when alone)."""
    if not others:
        return TWO_PI, TWO_PI
    ccw = min((a - theta) % TWO_PI for a in others)
    cw = min((theta - a) % TWO_PI for a in others)
    # a neighbour at the very same angle is on both sides: treat it as ahead ccw only
    if ccw == 0.0:
        ccw = TWO_PI if cw == 0.0 else ccw
    return ccw, cw


def ring_velocity(
    dx: float, dy: float, ring_radius: float, others: list[float], k_radial: float, k_tangential: float
) -> tuple[float, float, float, float]:
    """World velocity wish (vx, vy) and errors (radial m, tangential m) on the ring.

    Radial: v_r = -k_radial (d - R). Tangential (move toward the midpoint of the two angular
    neighbours, the discrete-Laplacian spreading rule): v_t = k_tangential R (gap_ccw - gap_cw) / 2.
    """
    d = math.hypot(dx, dy)
    theta = math.atan2(dy, dx)
    radial_err = d - ring_radius
    if others:
        ccw, cw = ring_gaps(theta, others)
        tangential_err = 0.5 * ring_radius * (ccw - cw)
    else:
        tangential_err = 0.0
    v_r = -k_radial * radial_err
    v_t = k_tangential * tangential_err
    c, s = math.cos(theta), math.sin(theta)
    return v_r * c - v_t * s, v_r * s + v_t * c, radial_err, tangential_err


@dataclass
class PerimeterLayer:
    """Layer 4: the finder's probe, then settling on the ring spread evenly among heard neighbours.

    Speaks while probing, and whenever the target is known and |d - R| < ring_capture. Settled
    (both errors within tolerance) means Wish(0, 0): the robot stops; it moves again only when an
    error exceeds settle_hysteresis x tolerance (e.g. a neighbour arrived or vanished).
    """

    params: BehaviourParams
    layer: int = Layer.PERIMETER

    def _probe(self, p: Perception, m: Memory) -> Wish | None:
        probe = m.probe
        was_on, m.was_on_target = m.was_on_target, p.on_target
        if probe is None:
            return None
        if m.target is not None:
            if probe.active:
                probe.abort()  # someone else's call arrived first: use it
            return None
        if probe.active and any(n.robot_id < m.robot_id and n.layer == int(Layer.PERIMETER) and n.on_target
                                and not math.isfinite(n.target_x) for n in m.neighbours):
            # two probers at once: the lower id goes on, the other makes room. A robot merely arriving on
            # the disc does not stop a probe under way (it waits, _wait): yielding to every lower id that
            # rolled in restarted the probe up to four times in a run, 60 sim s lost (runtime, perimeter8)
            probe.abort()
        if not probe.active:
            if not p.on_target or m.claimant is not None:
                probe.observe(p.x, p.y, p.on_target)
                return None
            if was_on:
                probe.start_inside(p.t, p.yaw)  # e.g. a call faded out while on the disc
            else:
                probe.start(p.t, p.x, p.y, p.yaw)  # this robot is a finder
        cmd = probe.update(p.t, p.x, p.y, p.on_target)
        if cmd is not None:
            # a leg pressing into a dead robot on the disc never ends: give it up after detour_hold s
            way = cmd[1] if cmd[0] == "heading" else math.atan2(probe.midpoint[1] - p.y, probe.midpoint[0] - p.x)
            retries = probe.retries
            probe.obstructed(p.t, p.x, p.y, p.on_target, blocking_body(p, m, self.params, way) is not None,
                             self.params.detour_hold)
            if probe.retries != retries:  # given up just now: the new leg's first command (or done, or idle)
                cmd = probe.update(p.t, p.x, p.y, p.on_target) if probe.active else None
        if cmd is None:
            if probe.phase == ProbePhase.DONE and probe.estimate is not None:
                cx, cy, r = probe.estimate
                m.target = TargetEstimate(cx, cy, r, p.t, committed=True)
            return None
        kind, heading = cmd
        if kind == "heading":
            # straight legs: turn in place until aligned, so the leg stays on its line
            return steer_heading(heading, self.params.probe_speed, p.yaw, self.params, align=0.1)
        mx, my = probe.midpoint
        ex, ey = mx - p.x, my - p.y
        dist = math.hypot(ex, ey)
        # a floor: a body does not creep at a few mm/s toward a point its noisy odometry jitters around
        s = max(min(self.params.probe_speed, dist), 0.3 * self.params.probe_speed)
        return steer(s * ex / dist, s * ey / dist, p.yaw, self.params, reverse=True)

    def propose(self, p: Perception, m: Memory) -> Wish | None:
        probing = self._probe(p, m)
        if probing is not None:
            m.on_ring, m.settled, m.perimeter_angle = False, False, math.nan
            return probing
        if m.target is None:
            m.on_ring, m.settled, m.perimeter_angle = False, False, math.nan
            return None
        prm = self.params
        R = ring_radius(m.target, prm)
        cx, cy = m.target.x, m.target.y
        dx, dy = p.x - cx, p.y - cy
        if abs(math.hypot(dx, dy) - R) >= prm.ring_capture:
            m.on_ring, m.settled, m.perimeter_angle = False, False, math.nan
            return None
        m.on_ring = True
        m.target.committed = True  # a robot on the ring is itself a caller
        m.perimeter_angle = math.atan2(dy, dx)
        others = [
            math.atan2(n.y - cy, n.x - cx)
            for n in m.neighbours
            if abs(math.hypot(n.x - cx, n.y - cy) - R) < prm.ring_capture
        ]
        vx, vy, e_r, e_t = ring_velocity(dx, dy, R, others, prm.k_radial, prm.k_tangential)
        speed = min(prm.congregate_speed, max(math.hypot(vx, vy), 0.5 * prm.congregate_speed))
        # the radial pull pressing into a body no neighbour explains (a dead robot): go round it first;
        # spreading into one on the ring with the gap midpoint beyond it: pass it
        slide = m.detour.passing(p, m, prm, cx, cy, R, e_t, (vx, vy), speed) if m.detour.pass_sign else None
        if slide is None:
            slide = m.detour.wish(p, m, prm, cx, cy, e_r, e_t, speed)
        if slide is None:
            slide = m.detour.passing(p, m, prm, cx, cy, R, e_t, (vx, vy), speed)
        if slide is not None:
            m.settled = False
            # forward only: a slide at right angles to the heading flips between forward and reverse every tick
            return steer(*slide, p.yaw, prm, reverse=False)
        slack = prm.settle_hysteresis if m.settled else 1.0
        m.settled = abs(e_r) < slack * prm.ring_tolerance and abs(e_t) < slack * prm.tangential_tolerance
        if m.settled:
            return Wish(0.0, 0.0)
        return steer(vx, vy, p.yaw, prm, reverse=True)
