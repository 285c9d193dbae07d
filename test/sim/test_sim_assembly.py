"""Self-assembly against the real pybullet World (no ROS): links, removal, lone robots vs the swarm on gap.yaml."""

from __future__ import annotations

import math
from pathlib import Path

import pybullet as p
import pytest

from collabots_ros.behaviour.assembly import Phase
from collabots_ros.sim.assembly_harness import (
    AssemblyHarness,
    HarnessParams,
    gap_scenario,
)
from collabots_ros.sim.physics import World
from collabots_ros.sim.scenario import Scenario


def line_scenario(xs: list[float], y: float = 1.5) -> Scenario:
    return Scenario.from_dict({
        "name": "line", "arena": {"width": 6.0, "height": 3.0}, "terrain": {"roughness": 0.0},
        "targets": [{"center": [5.0, 1.5], "radius": 0.5}],
        "robots": {"count": len(xs), "positions": [[x, y] for x in xs], "min_spacing": 0.16}})


def test_attach_refused_between_distant_bodies_and_detach_releases_both():
    with World(line_scenario([1.17, 1.0, 2.0])) as w:  # robot 1 behind robot 0
        w.spawn_robots([0.0, 0.0, 0.0])
        w.step(24)
        ok, reason = w.attach(0, 2)
        assert not ok and "0.83 m apart" in reason and w.links() == set()
        ok, _ = w.attach(0, 1)
        assert ok and w.links() == {(0, 1)}
        for _ in range(20):  # only robot 0 drives: linked, robot 1 is dragged along
            w.set_command(0, 0.2, 0.0)
            w.step(12)
        x1_linked = w.ground_truth(1)[0]
        assert x1_linked > 1.0 + 0.08  # robot 1 brakes on its own wheels, but is pulled along
        assert w.detach(1, 0) and w.links() == set()
        assert not w.detach(0, 1)
        x1 = w.ground_truth(1)[0]
        for _ in range(20):  # released: robot 0 leaves, robot 1 stays put
            w.set_command(0, 0.2, 0.0)
            w.step(12)
        assert w.ground_truth(1)[0] == pytest.approx(x1, abs=0.02)
        assert w.ground_truth(0)[0] - w.ground_truth(1)[0] > 0.17 + 0.3


def test_a_stopped_robot_keeps_its_body_where_the_world_brakes_it():
    with AssemblyHarness(line_scenario([2.0, 1.0]), assemble=False, seed=0) as h:
        for _ in range(10):
            h.tick()
        h.stop(0)
        for _ in range(10):  # cmd_timeout 0.5 s: the world brakes a body whose commands stop
            h.tick()
        x = h.world.ground_truth(0)[:2]
        for _ in range(20):
            h.tick()
        assert 0 not in h.controllers and 0 in h.world.robot_ids  # controller gone, body there
        assert math.dist(h.world.ground_truth(0)[:2], x) < 0.01


def test_robot_removed_while_linked_leaves_the_others_free():
    with AssemblyHarness(line_scenario([2.0, 1.83, 1.66]), seed=0) as h:
        w = h.world
        for body in range(3):
            h.assemblies[body].phase = Phase.MEMBER
            h.assemblies[body].heading_vote = 0.0
        for a, b in ((0, 1), (1, 2)):
            ok, reason = w.attach(a, b)
            assert ok, reason
            h.assemblies[a].link_result(b, True, True)
            h.assemblies[b].link_result(a, True, True)
        h.remove(1)
        assert w.links() == set()
        for _ in range(30):  # link_ttl = 2 s of silence from robot 1
            h.tick()
        assert h.assemblies[0].links == set() and h.assemblies[2].links == set()
        # and the two ends now move independently
        def dist() -> float:
            return math.dist(w.ground_truth(0)[:2], w.ground_truth(2)[:2])
        d0 = dist()
        for _ in range(15):  # one forward, one backward: a rigid link would keep their distance
            w.set_command(0, 0.2, 0.0)
            w.set_command(2, -0.2, 0.0)
            w.step(12)
        assert abs(dist() - d0) > 0.1


def test_cliff_sensor_reads_the_floor_and_the_drop_at_a_lip():
    d = {"name": "lip", "arena": {"width": 6.0, "height": 3.0},
         "terrain": {"roughness": 0.003, "resolution": 48, "difficult_zones": [
             {"kind": "gap", "center": [3.0, 1.5], "width": 0.2, "length": 3.0, "depth": 0.12, "axis": "x"}]},
         "targets": [{"center": [5.0, 1.5], "radius": 0.5}], "robots": {"count": 1, "positions": [[2.4, 1.5]]}}
    with World(Scenario.from_dict(d, "lip")) as w:
        r = w.params
        w.spawn_robots([0.0])
        w.step(24)
        assert w.cliff(0) < 0.01  # flat floor (3 mm roughness)
        seen = None
        for _ in range(600):  # drive at the trench (lip at x = 2.9) until the sensor reads a drop
            w.set_command(0, 0.2, 0.0)
            w.step(1)
            if w.cliff(0) > 0.02:
                seen = w.ground_truth(0)[0]
                break
        assert seen is not None and 2.9 - r.cliff_ahead - 0.02 <= seen <= 2.9 - r.cliff_ahead + 0.02
        assert w.cliff(0) == pytest.approx(r.cliff_range)  # 0.12 m deep: beyond the sensor's reach
        assert w.cliff_many([0]).shape == (1,)


def test_cliff_sensor_reads_no_drop_against_a_wall_or_an_obstacle():
    d = {"name": "walls", "arena": {"width": 4.0, "height": 4.0}, "terrain": {"roughness": 0.003, "resolution": 32,
         "obstacles": [{"shape": "box", "size": [0.4, 0.4], "center": [2.0, 2.0], "height": 0.2}]},
         "targets": [{"center": [3.5, 3.5], "radius": 0.3}], "robots": {"count": 2, "positions": [[0.3, 1.0], [1.55, 2.0]]}}
    with World(Scenario.from_dict(d, "walls")) as w:
        w.spawn_robots([math.pi, 0.0])  # robot 0 drives into the west wall, robot 1 into the box
        for _ in range(60):
            w.set_command(0, 0.1, 0.0)
            w.set_command(1, 0.1, 0.0)
            w.step(12)
        assert w.ground_truth(0)[0] < 0.09 and w.ground_truth(1)[0] > 1.7  # pressed against them
        assert w.cliff_many([0, 1]).max() < 0.01  # the sensor point is over the wall / box: no drop


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_lone_robot_never_reaches_the_light_across_the_gap(seed: int):
    """With its cliff sensor it stops at the lip and calls; nobody comes, so it never gets across (searching
    alone, it reaches the lip at 21-99 s in these seeds)."""
    with AssemblyHarness(gap_scenario(1, seed), assemble=True, seed=seed) as h:
        r = h.run(120.0, need=1)
        s = h.assemblies[0]
        assert not r.success and r.on_target == [] and r.crossed == []
        assert r.in_gap == []  # held at the lip by the cliff guard
        assert s.calling and s.call is not None and s.call.origin == 0


def test_lone_robot_without_layer_5_or_a_cliff_sensor_falls_in():
    with AssemblyHarness(gap_scenario(1, 0), assemble=False, seed=0) as h:
        r = h.run(120.0, need=1)  # searching alone, it drives in at 87 s
        assert not r.success and r.in_gap == [0]  # layers 0-4 alone drive into the trench
    with AssemblyHarness(gap_scenario(1, 1), seed=1, params=HarnessParams(cliff=False)) as h:
        r = h.run(30.0, need=1)
        assert not r.success and r.in_gap == [0]
        assert h.assemblies[0].phase is Phase.CALLER  # stranded in the trench, it only chirps


def test_swarm_self_assembles_crosses_the_gap_and_reaches_the_light():
    """6 robots, seed 7 (3 at the target at 80.8 s), each the real Controller with layer 5: the first robot held at the lip calls; a chain
    forms by local rules behind it, crosses, detaches, and 3 robots reach the target (its disc or the ring
    layer 4 forms round it); nobody falls in (docs/assembly.md for the other seeds)."""
    seed = 7
    with AssemblyHarness(gap_scenario(6, seed), seed=seed) as h:
        r = h.run(100.0, need=3)
        assert h.world.links() == set()  # everyone detached after crossing
    assert r.success and r.time < 100.0
    assert r.in_gap == [] and len(r.crossed) >= 4
    assert r.max_links >= 3 and r.attach_ok >= 3 and r.detach_ok >= 3


def ramp_line(count: int, angle: float) -> Scenario:
    """slope.yaml's 1.0 m ramp (foot at x = 2.5) and terrain (seed 3) at `angle`, `count` robots in a line at
    its foot."""
    return Scenario.from_dict({
        "name": "ramp", "seed": 3, "arena": {"width": 6.0, "height": 3.0},
        "terrain": {"roughness": 0.003, "resolution": 48, "difficult_zones": [
            {"kind": "slope", "center": [3.0, 1.5], "width": 3.0, "length": 1.0, "angle_deg": angle, "axis": "x"}]},
        "targets": [{"center": [5.0, 1.5], "radius": 0.5}],
        "robots": {"count": count, "positions": [[2.41 - 0.166 * k, 1.5] for k in range(count)], "min_spacing": 0.16}})


def drive_up(w: World, count: int, seconds: float) -> float:
    """All robots forward at 0.2 m/s; the rear-most robot's x at the end (or once it is on the plateau)."""
    rear = -math.inf
    while w.sim_time < seconds:
        for k in range(count):
            w.set_command(k, 0.2, 0.0)
        w.step(12)
        rear = min(w.ground_truth(k)[0] for k in range(count))
        if rear > 3.58:
            break
    return rear


def test_eight_hinged_robots_climb_a_20_deg_ramp_that_stops_one_robot_and_seven():
    """The force budget (docs/assembly.md, "Slopes"): 6.5 bodies fit on the 20 deg ramp and each lacks 0.18 N,
    so a chain needs 8 robots with every wheel loaded. The drawbar keeps them loaded."""
    with World(ramp_line(1, 20.0)) as w:
        w.spawn_robots([0.0])
        assert drive_up(w, 1, 15.0) < 2.7  # 1.68 N of weight along the ramp against 1.5 N of motor
    with World(ramp_line(7, 20.0)) as w:
        w.spawn_robots([0.0] * 7)
        w.step(24)
        for k in range(6):
            assert w.attach(k, k + 1, hinge=True)[0]
        assert drive_up(w, 7, 30.0) < 3.58  # 7 x 1.5 N < 6.5 x 1.68 N once the ramp is full
    with World(ramp_line(8, 20.0)) as w:
        w.spawn_robots([0.0] * 8)
        w.step(24)
        bodies = p.getNumBodies(physicsClientId=w._cid)
        for k in range(7):
            ok, reason = w.attach(k, k + 1, hinge=True)
            assert ok and "hinged" in reason
        assert p.getNumBodies(physicsClientId=w._cid) == bodies + 7  # one drawbar per pair
        w.step(120)
        # no robot hangs on its neighbours: every one carries its own weight (two ball joints straight
        # between the bodies left two of ten with no load on their wheels)
        assert min(w._reaction[:8, 2]) > 0.7 * 0.5 * 9.81
        assert drive_up(w, 8, 30.0) > 3.58  # the rear-most robot is on the plateau (13.6 s measured)
        w.detach(0, 1)
        assert (0, 1) not in w.links() and len(w.links()) == 6
        assert p.getNumBodies(physicsClientId=w._cid) == bodies + 6


SLOPE_GROUP = Path(__file__).resolve().parents[2] / "config" / "scenarios" / "slope_group.yaml"


def test_swarm_assembles_a_hinged_chain_by_local_rules_and_climbs_the_ramp():
    """slope_group.yaml (20 deg), 10 robots, seed 2: a robot held at the foot with no drop ahead calls for a
    hinged chain; 8 dock at its tail, push up together, let go on the plateau, and reach the light. Layer 5
    off (or a lone robot), nobody gets up (test_eight_hinged_robots_... above)."""
    seed = 2
    with AssemblyHarness(gap_scenario(10, seed, SLOPE_GROUP), seed=seed) as h:
        r = h.run(160.0, need=3)
        end = h.t + 20.0  # the chain lets go once its rear-most is ramp_pass past the call point
        while h.t < end and any(a.phase in (Phase.CROSS, Phase.RELEASE) for a in h.assemblies.values()):
            h.tick()
        r = h.result(3)
        hinged = [rid for rid, a in h.assemblies.items() if a.served]  # crossed for a call and let go
        bars = len(h.world._links.bars)
    assert r.success and len(r.crossed) >= 5
    assert r.max_links >= 7 and r.attach_ok >= 7 and r.detach_ok >= 7
    assert len(hinged) >= 5 and bars <= 2  # the climbers let go (a leftover pair below may still hold)
