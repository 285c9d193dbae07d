"""The marker builders and the onlooker's view, directly (no ROS graph)."""
from __future__ import annotations

import math

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from visualization_msgs.msg import Marker, MarkerArray

from collabots_ros.config_paths import find_scenario
from collabots_ros.sim.scenario import load_scenario
from collabots_ros.viz import palette
from collabots_ros.viz.markers import (
    FRAME,
    Look,
    MarkerSchedule,
    SwarmMarkers,
    chirp_markers,
    link_markers,
    pheromone_markers,
    ring_radius,
    robot_markers,
    scenario_markers,
    stamp,
)
from collabots_ros.viz.swarm_view import ChirpTrail, SwarmView


def by_ns(markers):
    out: dict[str, list] = {}
    for m in markers:
        out.setdefault(m.ns, []).append(m)
    return out


def rgba(m):
    return (m.color.r, m.color.g, m.color.b, m.color.a)


def view_with(robots, t=1.0):
    v = SwarmView(6.0, 6.0)
    ids = list(robots)
    v.update_truth(t, ids, [robots[i][0] for i in ids], [robots[i][1] for i in ids], [robots[i][2] for i in ids])
    return v


def test_scenario_markers_draw_every_feature_of_the_default_scenario():
    sc = load_scenario(find_scenario("default"))
    ring = ring_radius(sc, 0.08, 0.3)
    assert ring == pytest.approx(0.5 + 0.08 + 0.3)
    ns = by_ns(scenario_markers(sc, ring, t=2.5))
    assert set(ns) == {"arena", "obstacles", "targets", "ring"}  # default.yaml has no difficult zones
    assert len(ns["obstacles"]) == len(sc.terrain.obstacles) == 4
    types = sorted(m.type for m in ns["obstacles"])
    assert types == [Marker.CUBE, Marker.CUBE, Marker.CYLINDER, Marker.CYLINDER]
    cyl = next(m for m in ns["obstacles"] if m.type == Marker.CYLINDER and m.pose.position.x == 2.2)
    assert cyl.scale.x == pytest.approx(0.5) and cyl.pose.position.z == pytest.approx(0.1)
    (target,) = ns["targets"]
    assert (target.pose.position.x, target.pose.position.y, target.scale.x) == (4.6, 4.6, 1.0)
    (r,) = ns["ring"]
    assert all(math.hypot(p.x - 4.6, p.y - 4.6) == pytest.approx(ring) for p in r.points)
    arena = ns["arena"][0]
    assert max(p.x for p in arena.points) == 6.0 and max(p.y for p in arena.points) == 6.0
    for m in scenario_markers(sc, ring, t=2.5):
        assert m.header.frame_id == FRAME == "world"
        assert (m.header.stamp.sec, m.header.stamp.nanosec) == (2, 500_000_000)
        assert m.lifetime.sec == 0 and m.lifetime.nanosec == 0


@pytest.mark.parametrize("name,colour", [("gap", palette.GAP), ("slope", palette.SLOPE)])
def test_difficult_zones_are_flat_boxes_over_their_extent(name, colour):
    sc = load_scenario(find_scenario(name))
    zones = by_ns(scenario_markers(sc, 1.0))["zones"]
    assert len(zones) == len(sc.terrain.difficult_zones) >= 1
    for m, z in zip(zones, sc.terrain.difficult_zones):
        x0, x1, y0, y1 = z.extent()
        assert m.type == Marker.CUBE and m.text == name
        assert (m.scale.x, m.scale.y) == pytest.approx((x1 - x0, y1 - y0))
        assert (m.pose.position.x, m.pose.position.y) == pytest.approx(((x0 + x1) / 2, (y0 + y1) / 2))
        assert rgba(m) == pytest.approx(colour)


def test_robots_are_bodies_coloured_by_layer_with_a_heading_arrow():
    v = view_with({3: (1.0, 2.0, math.pi / 2), 7: (4.0, 4.0, 0.0)})
    v.update_pose(3, 4, [])  # perimeter
    markers, drawn = robot_markers(v, Look(robot_radius=0.1), set())
    assert drawn == {3, 7}
    ns = by_ns(markers)
    body3 = next(m for m in ns["robots"] if m.id == 3)
    assert rgba(body3) == pytest.approx(palette.LAYER_COLOURS[4])
    assert rgba(next(m for m in ns["robots"] if m.id == 7)) == pytest.approx(palette.UNKNOWN_LAYER)
    assert body3.scale.x == pytest.approx(0.2)
    arrow = next(m for m in ns["headings"] if m.id == 3)
    tail, tip = arrow.points
    assert (tail.x, tail.y) == pytest.approx((1.0, 2.0))
    assert (tip.x - tail.x, tip.y - tail.y) == pytest.approx((0.0, 0.25), abs=1e-9)  # facing +y
    assert "comm_range" not in ns


def test_a_robot_that_is_gone_is_deleted_and_comm_range_is_optional():
    look = Look(show_comm_range=True, comm_range=1.5)
    v = view_with({1: (1, 1, 0), 2: (2, 2, 0)})
    _, drawn = robot_markers(v, look, set())
    v = view_with({1: (1, 1, 0)}, t=1.2)
    markers, drawn = robot_markers(v, look, drawn)
    deletes = {(m.ns, m.id) for m in markers if m.action == Marker.DELETE}
    assert deletes == {("robots", 2), ("headings", 2), ("comm_range", 2)}
    ring = next(m for m in markers if m.ns == "comm_range" and m.action == Marker.ADD)
    assert all(math.hypot(p.x - 1, p.y - 1) == pytest.approx(1.5) for p in ring.points)
    assert drawn == {1}


def test_links_are_drawn_once_between_both_ends():
    v = view_with({0: (0, 0, 0), 1: (1, 0, 0), 2: (2, 0, 0)})
    v.update_pose(0, 5, [1])
    v.update_pose(1, 5, [0, 2, 9])  # 9 is not in the ground truth: nothing to draw it to
    m = link_markers(v)
    assert m.type == Marker.LINE_LIST and len(m.points) == 4
    assert v.link_pairs() == [(0, 1), (1, 2)]
    assert link_markers(view_with({0: (0, 0, 0)})).action == Marker.DELETE


def test_chirp_relays_join_each_hop_to_the_nearest_copy_of_the_previous_hop():
    trail = ChirpTrail(lifetime=1.0)
    assert trail.add(0.0, 0.0, 0.0, origin=5, seq=1, hops=0, kind=1) is None  # the origin: no line yet
    trail.add(0.1, 3.0, 0.0, origin=5, seq=1, hops=1, kind=1)
    seg = trail.add(0.2, 3.5, 1.0, origin=5, seq=1, hops=2, kind=1)
    assert (seg.x0, seg.y0, seg.x1, seg.y1) == (3.0, 0.0, 3.5, 1.0)
    assert trail.add(0.2, 9.0, 9.0, origin=6, seq=1, hops=1, kind=0) is None  # another call, origin unheard
    assert len(trail.segments) == 2
    trail.expire(1.15)
    assert [(s.x1, s.y1) for s in trail.segments] == [(3.5, 1.0)]
    trail.expire(10.0)
    assert trail.segments == [] and trail.copies == {}


def test_chirp_marker_is_coloured_by_kind_and_deleted_when_quiet():
    v = view_with({0: (0, 0, 0)})
    v.add_chirp(1.0, 0.0, 0.0, 0, 1, 0, 2)
    v.add_chirp(1.0, 1.0, 0.0, 0, 1, 1, 2)
    m = chirp_markers(v)
    assert m.type == Marker.LINE_LIST and len(m.points) == 2
    assert (m.colors[0].r, m.colors[0].g, m.colors[0].b) == pytest.approx(palette.CHIRP_COLOURS[2][:3])
    v.update_truth(3.0, [0], [0.0], [0.0], [0.0])
    assert chirp_markers(v).action == Marker.DELETE


def test_pheromone_is_merged_once_per_deposit_and_evaporates_with_sim_time():
    v = view_with({0: (0, 0, 0)}, t=0.0)
    a, b, c = 0, 1, 2  # places (0,0), (0.5,0), (1,0) of the 0.5 m grid
    v.add_deposit("3:1", 3, [a, b], [b, c], [1.0, 0.9], 1)
    v.add_deposit("3:1", 3, [a, b], [b, c], [1.0, 0.9], 1)  # a relayed copy: merged once
    edges = v.pheromone_edges(0.0)
    assert [(e[0], e[1], e[2], e[3]) for e in edges] == [(0.0, 0.0, 0.5, 0.0), (0.5, 0.0, 1.0, 0.0)]
    first = edges[0][4]
    assert first == pytest.approx(0.33, abs=1e-6)  # tau_max * s * delta from empty, over tau_max
    assert v.pheromone.duplicates == 1
    v.update_truth(10.0, [0], [0.0], [0.0], [0.0])  # 10 s = 10 evaporation iterations of rho 0.1
    assert v.pheromone_edges(0.0)[0][4] == pytest.approx(first * 0.9 ** 10, rel=1e-6)
    m = pheromone_markers(v, Look(pheromone_threshold=0.0))
    assert m.type == Marker.LINE_LIST and len(m.points) == len(m.colors) == 4
    assert m.colors[0].a > m.colors[2].a  # the stronger edge is drawn more opaque
    assert pheromone_markers(v, Look(pheromone_threshold=0.5)).action == Marker.DELETE


def test_absurd_inputs_are_rejected_and_counted():
    v = SwarmView(6.0, 6.0)
    v.update_truth(1.0, [0, 1, 5000], [1.0, math.nan, 1.0], [1.0, 1.0, 1.0], [0.0, 0.0, 0.0])
    assert set(v.robots) == {0} and v.rejected == 2
    v.update_truth(math.inf, [0], [1.0], [1.0], [0.0])
    v.add_chirp(1.0, math.nan, 0.0, 0, 1, 0, 0)
    v.add_deposit("1:1", 1, [0], [99999], [1.0], 0)   # no such place
    v.add_deposit("1:2", 1, [0], [1], [math.inf], 0)
    v.update_pose(0, 999, [])
    assert v.rejected == 7
    assert v.t == 1.0 and v.pheromone_edges(0.0) == []


def test_schedule_throttles_live_static_and_pheromone_groups():
    s = MarkerSchedule(rate=5.0, static_period=2.0, pheromone_period=1.0)
    due = [(round(t * 0.1, 1), s.due(t * 0.1)) for t in range(31)]  # ground truth at 10 Hz for 3 s
    live = [t for t, d in due if d[0]]
    assert live == pytest.approx([0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8, 2.0, 2.2, 2.4, 2.6, 2.8, 3.0])
    assert [t for t, d in due if d[1]] == pytest.approx([0.0, 2.0])
    assert [t for t, d in due if d[2]] == pytest.approx([0.0, 1.0, 2.0, 3.0])
    assert s.due(0.5)[1]  # the clock went back (a replay restarted): everything again


def test_a_frame_round_trips_through_cdr():
    sc = load_scenario(find_scenario("gap"))
    v = view_with({0: (1, 1, 0.3), 1: (1.4, 1, 0)})
    v.update_pose(0, 5, [1])
    drawing = SwarmMarkers(sc, 1.0, Look(), MarkerSchedule())
    frame = drawing.frame(v)
    assert {m.ns for m in frame} >= {"arena", "zones", "targets", "ring", "robots", "headings", "links"}
    assert drawing.frame(v) == []  # same sim time: throttled
    back = deserialize_message(serialize_message(MarkerArray(markers=frame)), MarkerArray)
    assert [(m.ns, m.id, m.type, m.action) for m in back.markers] == [(m.ns, m.id, m.type, m.action) for m in frame]


def test_stamp_splits_seconds():
    assert (stamp(12.999999999).sec, stamp(12.25).nanosec) == (12, 250_000_000)
    assert stamp(12.9999999999).nanosec <= 999_999_999
