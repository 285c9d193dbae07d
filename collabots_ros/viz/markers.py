"""Marker builders: a scenario or a SwarmView in, visualization_msgs/Marker lists out (frame `world`).

Pure (no rclpy): the markers node only calls these and publishes the result. Every marker has
lifetime 0 and is replaced or deleted explicitly, so RViz and Foxglove show the same thing whatever
their clock (the stamps are sim time, a bag's log times are wall time). Namespaces: docs/visualisation.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Quaternion
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker

from collabots_ros.sim.scenario import GapZone, Scenario
from collabots_ros.specs.robot import DEFAULTS as ROBOT
from collabots_ros.viz import palette
from collabots_ros.viz.palette import RGBA
from collabots_ros.viz.swarm_view import SwarmView

FRAME = "world"
# namespaces drawn from the scenario alone (republished every static_period), then the live ones
STATIC_NAMESPACES = ("arena", "obstacles", "zones", "targets", "ring")
LIVE_NAMESPACES = ("robots", "headings", "comm_range", "links", "chirps", "pheromone")
CIRCLE_SEGMENTS = 48
BODY_HEIGHT = 0.06
HEADING_LENGTH = 2.5  # robot radii from the centre to the arrow's tip


@dataclass(frozen=True)
class Look:
    """How the live markers are drawn (node parameters)."""
    robot_radius: float = 0.08
    comm_range: float = ROBOT["comm_range"]  # m, the robot parameter's default
    show_comm_range: bool = False
    pheromone_threshold: float = 0.02


def stamp(t: float) -> Time:
    t = max(t, 0.0)
    sec = math.floor(t)
    return Time(sec=sec, nanosec=min(round((t - sec) * 1e9), 999_999_999))


def colour(c: RGBA) -> ColorRGBA:
    return ColorRGBA(r=float(c[0]), g=float(c[1]), b=float(c[2]), a=float(c[3]))


def yaw_quaternion(yaw: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def _marker(t: float, ns: str, mid: int, mtype: int, c: RGBA) -> Marker:
    m = Marker(header=Header(stamp=stamp(t), frame_id=FRAME), ns=ns, id=int(mid), type=mtype,
               action=Marker.ADD)
    m.pose.orientation.w = 1.0
    m.color = colour(c)
    m.frame_locked = False
    return m


def delete(t: float, ns: str, mid: int) -> Marker:
    return Marker(header=Header(stamp=stamp(t), frame_id=FRAME), ns=ns, id=int(mid), action=Marker.DELETE)


def circle_points(cx: float, cy: float, r: float, z: float = 0.0, n: int = CIRCLE_SEGMENTS) -> list[Point]:
    return [Point(x=cx + r * math.cos(2 * math.pi * k / n), y=cy + r * math.sin(2 * math.pi * k / n), z=z)
            for k in range(n + 1)]


def _circle(t: float, ns: str, mid: int, cx: float, cy: float, r: float, c: RGBA, width: float,
            z: float = 0.01) -> Marker:
    m = _marker(t, ns, mid, Marker.LINE_STRIP, c)
    m.scale.x = width
    m.points = circle_points(cx, cy, r, z)
    return m


def _lines(t: float, ns: str, mid: int, segments, colours: list[RGBA] | RGBA, width: float,
           z: float) -> Marker:
    """A LINE_LIST of (x0, y0, x1, y1) segments, one colour or one per segment; DELETE if empty."""
    if not segments:
        return delete(t, ns, mid)
    single = not isinstance(colours, list)
    m = _marker(t, ns, mid, Marker.LINE_LIST, colours if single else (1.0, 1.0, 1.0, 1.0))
    m.scale.x = width
    pts, cols = [], []
    for k, (x0, y0, x1, y1) in enumerate(segments):
        pts += [Point(x=float(x0), y=float(y0), z=z), Point(x=float(x1), y=float(y1), z=z)]
        if not single:
            c = colour(colours[k])
            cols += [c, c]
    m.points = pts
    m.colors = cols
    return m


def ring_radius(scenario: Scenario, robot_radius: float, ring_margin: float, perimeter_radius: float = -1.0) -> float:
    """The desired ring as the robots derive it (behaviour: target radius + robot radius + margin)."""
    if perimeter_radius > 0:
        return perimeter_radius
    return scenario.targets[0].radius + robot_radius + ring_margin


def scenario_markers(scenario: Scenario, ring: float, t: float = 0.0) -> list[Marker]:
    """Arena outline, obstacles, difficult zones (gaps, slopes), target discs and the desired ring."""
    out = []
    w, h = scenario.arena.width, scenario.arena.height
    arena = _marker(t, "arena", 0, Marker.LINE_STRIP, palette.ARENA)
    arena.scale.x = 0.03
    arena.points = [Point(x=x, y=y, z=0.0) for x, y in ((0, 0), (w, 0), (w, h), (0, h), (0, 0))]
    out.append(arena)
    for k, ob in enumerate(scenario.terrain.obstacles):
        if ob.shape == "cylinder":
            m = _marker(t, "obstacles", k, Marker.CYLINDER, palette.OBSTACLE)
            m.scale.x = m.scale.y = 2 * float(ob.radius)
        else:
            m = _marker(t, "obstacles", k, Marker.CUBE, palette.OBSTACLE)
            m.scale.x, m.scale.y = float(ob.size[0]), float(ob.size[1])
        m.scale.z = float(ob.height)
        m.pose.position.x, m.pose.position.y, m.pose.position.z = ob.center[0], ob.center[1], ob.height / 2
        out.append(m)
    for k, zone in enumerate(scenario.terrain.difficult_zones):
        x0, x1, y0, y1 = zone.extent()
        m = _marker(t, "zones", k, Marker.CUBE, palette.GAP if isinstance(zone, GapZone) else palette.SLOPE)
        m.scale.x, m.scale.y, m.scale.z = x1 - x0, y1 - y0, 0.004
        m.pose.position.x, m.pose.position.y, m.pose.position.z = (x0 + x1) / 2, (y0 + y1) / 2, 0.002
        m.text = zone.kind  # RViz ignores text on a cube; kept so a reader of the bag can tell them apart
        out.append(m)
    for k, target in enumerate(scenario.targets):
        m = _marker(t, "targets", k, Marker.CYLINDER, palette.TARGET)
        m.scale.x = m.scale.y = 2 * target.radius
        m.scale.z = 0.004
        m.pose.position.x, m.pose.position.y, m.pose.position.z = target.center[0], target.center[1], 0.002
        out.append(m)
    cx, cy = scenario.targets[0].center
    out.append(_circle(t, "ring", 0, cx, cy, ring, palette.RING, 0.015))
    return out


def robot_markers(view: SwarmView, look: Look, drawn: set[int]) -> tuple[list[Marker], set[int]]:
    """Bodies (layer colour), heading arrows and optional comm-range circles; DELETEs for robots gone
    since the last call (`drawn`: the ids drawn then). Returns the markers and the ids drawn now."""
    t, r = view.t, look.robot_radius
    out = []
    for rid, p in sorted(view.robots.items()):
        c = palette.layer_colour(view.layers.get(rid))
        body = _marker(t, "robots", rid, Marker.CYLINDER, c)
        body.scale.x = body.scale.y = 2 * r
        body.scale.z = BODY_HEIGHT
        body.pose.position.x, body.pose.position.y, body.pose.position.z = p.x, p.y, BODY_HEIGHT / 2
        body.pose.orientation = yaw_quaternion(p.yaw)
        out.append(body)
        arrow = _marker(t, "headings", rid, Marker.ARROW, (0.05, 0.05, 0.05, 1.0))
        z = BODY_HEIGHT + 0.005
        arrow.points = [Point(x=p.x, y=p.y, z=z),
                        Point(x=p.x + HEADING_LENGTH * r * math.cos(p.yaw),
                              y=p.y + HEADING_LENGTH * r * math.sin(p.yaw), z=z)]
        arrow.scale.x, arrow.scale.y, arrow.scale.z = 0.25 * r, 0.5 * r, 0.6 * r  # shaft, head dia, head length
        out.append(arrow)
        if look.show_comm_range:
            out.append(_circle(t, "comm_range", rid, p.x, p.y, look.comm_range, palette.COMM_RANGE, 0.01))
    now = set(view.robots)
    for rid in sorted(drawn - now):
        out += [delete(t, "robots", rid), delete(t, "headings", rid)]
        if look.show_comm_range:
            out.append(delete(t, "comm_range", rid))
    return out, now


def link_markers(view: SwarmView) -> Marker:
    segs = [(view.robots[i].x, view.robots[i].y, view.robots[j].x, view.robots[j].y) for i, j in view.link_pairs()]
    return _lines(view.t, "links", 0, segs, palette.LINK, 0.03, BODY_HEIGHT + 0.01)


def chirp_markers(view: SwarmView) -> Marker:
    segs = view.chirps.segments
    cols = [palette.CHIRP_COLOURS[s.kind] if 0 <= s.kind < len(palette.CHIRP_COLOURS) else palette.CHIRP_COLOURS[0]
            for s in segs]
    return _lines(view.t, "chirps", 0, [(s.x0, s.y0, s.x1, s.y1) for s in segs], cols, 0.02, 0.12)


def pheromone_markers(view: SwarmView, look: Look) -> Marker:
    edges = view.pheromone_edges(look.pheromone_threshold)
    return _lines(view.t, "pheromone", 0, [e[:4] for e in edges], [palette.pheromone_colour(e[4]) for e in edges],
                  0.04, 0.005)


@dataclass
class MarkerSchedule:
    """Which groups are due at sim time t: live ones every 1/rate, the scenario and pheromone less often
    (they change slowly; the pheromone line list is the largest marker)."""
    rate: float = 5.0
    static_period: float = 2.0
    pheromone_period: float = 1.0
    _live: float | None = None
    _static: float | None = None
    _pheromone: float | None = None

    @staticmethod
    def _due(last: float | None, t: float, period: float) -> bool:
        return last is None or t < last or t - last >= period - 1e-9

    def due(self, t: float) -> tuple[bool, bool, bool]:
        """(live, static, pheromone); marks what is due as done."""
        live = self._due(self._live, t, 1.0 / self.rate)
        if not live:
            return False, False, False
        self._live = t
        static = self._due(self._static, t, self.static_period)
        if static:
            self._static = t
        pher = self._due(self._pheromone, t, self.pheromone_period)
        if pher:
            self._pheromone = t
        return True, static, pher


class SwarmMarkers:
    """The markers node's output, decided without ROS: call frame() after each ground-truth update."""

    def __init__(self, scenario: Scenario, ring: float, look: Look, schedule: MarkerSchedule):
        self.scenario, self.ring, self.look, self.schedule = scenario, ring, look, schedule
        self.drawn: set[int] = set()

    def frame(self, view: SwarmView) -> list[Marker]:
        """The markers due at view.t (empty when throttled)."""
        live, static, pher = self.schedule.due(view.t)
        if not live:
            return []
        out = scenario_markers(self.scenario, self.ring, view.t) if static else []
        robots, self.drawn = robot_markers(view, self.look, self.drawn)
        out += robots
        out += [link_markers(view), chirp_markers(view)]
        if pher:
            out.append(pheromone_markers(view, self.look))
        return out
