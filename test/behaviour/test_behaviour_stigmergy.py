"""Stigmergic navigation (behaviour/layers/guided.py): the choice along a trail, the arbitration rule, relays."""
import math
from dataclasses import replace

import numpy as np
import pytest

from collabots_ros.behaviour.chirp import TargetEstimate
from collabots_ros.behaviour.controller import Controller
from collabots_ros.behaviour.layers.guided import Stigmergy
from collabots_ros.behaviour.layers.shared import Memory
from collabots_ros.behaviour.params import BehaviourError, BehaviourParams
from collabots_ros.behaviour.perception import Layer, Perception
from collabots_ros.core.pheromone import PheromoneParams, PheromoneTable
from collabots_ros.core.topomap import TopologicalMap
from collabots_ros.core.trail import Trail

SPACING = 0.5
# a 6 x 4 m arena; the trail goes up along x = 2.5 to the opening at y = 3.5, through it, then down to
# the target at (5, 1): the straight line from (2.5, 1) to the target is through the (unmapped) wall
TRAIL_XY = [(1.0, 1.0), (1.5, 1.0), (2.0, 1.0), (2.5, 1.0), (2.5, 1.5), (2.5, 2.0), (2.5, 2.5), (2.5, 3.0),
            (2.5, 3.5), (3.0, 3.5), (3.5, 3.5), (4.0, 3.0), (4.5, 2.5), (5.0, 2.0), (5.0, 1.5), (5.0, 1.0)]


def world(params=None, pheromone=None):
    topomap = TopologicalMap.grid(0.0, 0.0, 6.0, 4.0, SPACING)
    table = PheromoneTable(pheromone or PheromoneParams(), owner="7")
    prm = params or BehaviourParams()
    return prm, topomap, table, Stigmergy(prm, topomap, table, np.random.default_rng(3), SPACING)


def lay(topomap, table, times=3):
    path = [topomap.nearest_place(x, y) for x, y in TRAIL_XY]
    for _ in range(times):
        table.deposit(path, hops=1.0)
    return path


def percept(x, y, yaw=0.0, t=0.0, ranges=None):
    angles = np.linspace(-math.pi, math.pi, 16, endpoint=False)
    r = np.full(16, 0.5) if ranges is None else ranges
    return Perception(t=t, x=x, y=y, yaw=yaw, ranges=r, ray_angles=angles, range_max=0.5)


def wall_ahead():
    r = np.full(16, 0.5)
    r[8] = 0.15  # bearing 0: 0.07 m of clearance in front
    return r


def test_the_choice_rule_keeps_to_the_trail_past_the_straight_line_to_the_goal():
    prm, topomap, table, s = world()
    path = lay(topomap, table)
    goal = path[-1]
    here = path[3]  # (2.5, 1.0): the goal is straight ahead through the wall, the trail goes up
    s.recent.append(path[2])  # it came along the trail from there
    picks = [s.choose(here, goal) for _ in range(400)]
    up = sum(p == path[4] for p in picks) / len(picks)
    assert up > 0.8, up
    # with pheromone alone (beta = 0) the trail still wins; with no pheromone the heuristic does
    s.params.trail_beta = 0.0
    assert sum(s.choose(here, goal) == path[4] for _ in range(400)) / 400 > 0.8
    s.params.trail_beta = 1.0
    bare = Stigmergy(prm, topomap, PheromoneTable(owner="8"), np.random.default_rng(1), SPACING)
    bare.recent.append(path[2])
    toward = topomap.nearest_place(3.0, 1.0)
    assert sum(bare.choose(here, goal) == toward for _ in range(400)) / 400 > sum(
        bare.choose(here, goal) == path[4] for _ in range(400)) / 400


def test_a_walk_pushed_back_along_the_trail_keeps_to_it_and_never_takes_a_link_off_it():
    _, topomap, table, s = world()
    path = lay(topomap, table)
    goal = path[-1]
    here = path[5]  # (2.5, 2.0) on the way up; the goal lies through the wall to the right
    # it had walked on to path[6] and path[7] and was pushed back here: its forward links are "just left"
    s.recent.extend([path[4], path[5], path[6], path[7]])
    picks = {s.choose(here, goal) for _ in range(200)}
    assert picks <= {path[4], path[6]}, picks  # trail links only, never the straight line toward the goal
    assert path[6] in picks
    s.recent.clear()
    s.recent.append(path[4])
    assert {s.choose(here, goal) for _ in range(200)} == {path[6]}  # on along the trail
    # off the trail's end (no trail link leads on) the rule picks among every link again
    end = topomap.nearest_place(0.0, 3.5)
    assert s.choose(end, goal) is not None


def test_wander_is_taken_over_near_a_trail_and_not_far_from_one():
    _, topomap, table, s = world()
    lay(topomap, table)
    m = Memory(robot_id=7)
    s.heard_goal = topomap.nearest_place(5.0, 1.0)
    w = s.propose(percept(1.6, 1.4), m, int(Layer.WANDER))
    assert w is not None and s.active
    far = world()[3]
    far.table = table  # the same trail, a robot far from it
    assert far.propose(percept(0.3, 3.7), m, int(Layer.WANDER)) is None


def test_light_and_a_called_robot_keep_their_straight_line_until_it_is_blocked():
    prm, topomap, table, _ = world()
    lay(topomap, table)
    m = Memory(robot_id=7, target=TargetEstimate(5.0, 1.0, 0.5, 0.0))
    for winner in (int(Layer.GUIDED), int(Layer.CONGREGATE)):
        s2 = Stigmergy(prm, topomap, table, np.random.default_rng(2), SPACING)
        assert s2.propose(percept(2.5, 1.0, t=0.0), m, winner) is None  # free ahead
        t, took = 0.0, None
        while t < 10.0 and took is None:
            t += 0.1
            took = s2.propose(percept(2.5, 1.0, t=t, ranges=wall_ahead()), m, winner)
            if took is None:
                assert t < prm.trail_blocked + 0.05  # not before it has been pressed trail_blocked s
        assert took is not None and t == pytest.approx(prm.trail_blocked, abs=0.15)
        assert s2.counters.blocked == 1
        # it keeps to the trail even once free, while the detour leads away from the goal (2.5 m away when
        # blocked; 3.2 m up at the opening) ...
        assert s2.propose(percept(2.5, 1.2, t=t + 1.0), m, winner) is not None
        assert s2.propose(percept(2.5, 3.0, t=t + 20.0), m, winner) is not None
        # ... until the trail has brought it one spacing nearer the goal than where it was blocked (1.6 m)
        assert s2.propose(percept(4.5, 2.5, t=t + 22.0), m, winner) is None
        assert s2.propose(percept(4.5, 2.5, t=t + 22.1), m, winner) is None  # the straight line again
        # at most trail_hold s, even if the trail never gets it nearer
        s3 = Stigmergy(prm, topomap, table, np.random.default_rng(2), SPACING)
        t = 0.0
        while s3.counters.blocked == 0:
            t += 0.1
            s3.propose(percept(2.5, 1.0, t=t, ranges=wall_ahead()), m, winner)
        assert s3.propose(percept(2.5, 3.0, t=t + prm.trail_hold - 0.1), m, winner) is not None
        assert s3.propose(percept(2.5, 3.0, t=t + prm.trail_hold + 0.1), m, winner) is None


def test_a_crowd_of_heard_robots_ahead_is_not_a_blocked_straight_line():
    from collabots_ros.behaviour.perception import Neighbour
    prm, topomap, table, _ = world()
    lay(topomap, table)
    # the ray straight ahead hits at 0.15 m: a heard robot's body centred 0.08 m behind that surface
    m = Memory(robot_id=7, target=TargetEstimate(5.0, 1.0, 0.5, 0.0),
               neighbours=[Neighbour(robot_id=3, x=2.5 + 0.15 + 0.08, y=1.0, stamp=0.0)])
    s = Stigmergy(prm, topomap, table, np.random.default_rng(2), SPACING)
    t = 0.0
    while t < 2 * prm.trail_blocked:
        t += 0.1
        m.neighbours = [replace(m.neighbours[0], stamp=t)]  # Neighbours are frozen
        assert s.propose(percept(2.5, 1.0, t=t, ranges=wall_ahead()), m, int(Layer.CONGREGATE)) is None
    assert s.counters.blocked == 0
    # the same ray hit with nobody heard there is an obstacle: handed over after trail_blocked s
    m.neighbours = []
    took, t0 = None, t
    while took is None and t < t0 + 2 * prm.trail_blocked:
        t += 0.1
        took = s.propose(percept(2.5, 1.0, t=t, ranges=wall_ahead()), m, int(Layer.CONGREGATE))
    assert took is not None and s.counters.blocked == 1


def test_never_over_the_ring_protection_or_self_assembly_and_not_when_switched_off():
    _, topomap, table, s = world()
    lay(topomap, table)
    s.heard_goal = topomap.nearest_place(5.0, 1.0)
    m = Memory(robot_id=7)
    for winner in (Layer.AVOID, Layer.PERIMETER, Layer.ASSEMBLY):
        assert s.propose(percept(1.6, 1.0), m, int(winner)) is None
    off = world(BehaviourParams(trails=False))
    lay(off[1], off[2])
    assert off[3].propose(percept(1.6, 1.0), m, int(Layer.WANDER)) is None


def test_a_follower_walks_the_trail_to_the_goal():
    """Kinematic point robot driven by the trail's commands only: it gets from the start to the target."""
    _, topomap, table, s = world()
    lay(topomap, table)
    s.heard_goal = topomap.nearest_place(5.0, 1.0)
    m = Memory(robot_id=7)
    x, y, yaw, t, dt = 1.0, 1.0, 0.0, 0.0, 0.1
    visited = set()
    while t < 120.0 and math.dist((x, y), (5.0, 1.0)) > 0.3:
        w = s.propose(percept(x, y, yaw, t), m, int(Layer.WANDER))
        assert w is not None
        yaw += w.omega * dt
        x, y = x + w.v * math.cos(yaw) * dt, y + w.v * math.sin(yaw) * dt
        assert not (2.9 < x < 3.1 and y < 3.2), f"went through the wall at ({x:.2f}, {y:.2f})"
        visited.add(topomap.nearest_place(x, y))
        t += dt
    assert math.dist((x, y), (5.0, 1.0)) <= 0.3, (x, y, t)
    assert topomap.nearest_place(2.5, 3.5) in visited


def test_a_heard_trail_names_its_goal_and_is_relayed_aged_up_to_the_hop_limit():
    _, topomap, table, s = world(BehaviourParams(trail_relay_hops=2))
    other = PheromoneTable(owner="3")
    path = [topomap.nearest_place(x, y) for x, y in TRAIL_XY]
    dep = other.deposit(path, hops=1.0)
    assert table.merge(dep)
    relay = s.heard(dep, path, relay_hops=0)
    assert s.heard_goal == path[-1]
    assert relay is not None and relay.deposit_id == dep.deposit_id and relay.sender == "7"
    assert relay.amounts == pytest.approx([a * 0.9 for a in dep.amounts])
    assert s.heard(dep, path, relay_hops=1) is not None
    assert s.heard(dep, path, relay_hops=2) is None
    noage = world(pheromone=PheromoneParams(aging=False))[3]
    assert noage.heard(dep, path, 0).amounts == dep.amounts
    s.heard(dep, [10**6], 0)  # a path of places this map has not: no goal learnt from it
    assert s.heard_goal == path[-1] and s.counters.ignored == 1
    # the relayed copy is the same deposit: a table that has it already takes it once
    assert not table.merge(relay)


def test_the_controller_reports_a_trail_step_as_layer_2():
    prm, topomap, table, s = world()
    lay(topomap, table)
    s.heard_goal = topomap.nearest_place(5.0, 1.0)
    c = Controller(7, prm, np.random.default_rng(0), stigmergy=s)
    a = c.step(percept(1.6, 1.2))
    assert a.layer == int(Layer.GUIDED) and s.active
    bare = Controller(7, BehaviourParams(), np.random.default_rng(0))
    assert bare.step(percept(1.6, 1.2)).layer == int(Layer.WANDER)


def test_trail_deposits_on_the_table_the_follower_reads():
    _, topomap, table, s = world()
    trail = Trail(topomap, table)
    for x, y in TRAIL_XY[:-1]:
        assert trail.visit(x, y, False) is None
    assert trail.visit(*TRAIL_XY[-1], True) is not None
    assert s.on_trail(topomap.nearest_place(2.5, 2.0))


def test_params_switch_and_counts_are_checked():
    with pytest.raises(BehaviourError, match="trails must be true or false"):
        BehaviourParams(trails=1)
    with pytest.raises(BehaviourError, match="trail_relay_hops must be an int"):
        BehaviourParams(trail_relay_hops=2.5)
    with pytest.raises(BehaviourError, match="trail_speed must be > 0"):
        BehaviourParams(trail_speed=0.0)
    assert BehaviourParams(trail_beta=0.0).trail_beta == 0.0
    with pytest.raises(ValueError, match="spacing"):
        Stigmergy(BehaviourParams(), TopologicalMap.grid(0, 0, 1, 1, 0.5), PheromoneTable(), np.random.default_rng(),
                  0.0)
