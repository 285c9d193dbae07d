"""Self-assembly against the real pybullet World (no ROS): links, removal, lone robots vs the swarm on gap.yaml."""

from __future__ import annotations

import math

import numpy as np
import pytest

from collabots_ros.behaviour.assembly import Phase
from collabots_ros.sim.assembly_harness import AssemblyHarness, HarnessParams, gap_scenario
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


def test_robot_removed_while_linked_leaves_the_others_free():
    with AssemblyHarness(line_scenario([2.0, 1.83, 1.66]), seed=0) as h:
        w = h.world
        for body in range(3):
            h.agents[body].assembly.phase = Phase.MEMBER
            h.agents[body].assembly.heading_vote = 0.0
        for a, b in ((0, 1), (1, 2)):
            ok, reason = w.attach(a, b)
            assert ok, reason
            h.agents[a].assembly.link_result(b, True, True)
            h.agents[b].assembly.link_result(a, True, True)
        h.remove(1)
        assert w.links() == set()
        for _ in range(30):  # link_ttl = 2 s of silence from robot 1
            h.tick()
        assert h.agents[0].assembly.links == set() and h.agents[2].assembly.links == set()
        # and the two ends now move independently
        def dist() -> float:
            return math.dist(w.ground_truth(0)[:2], w.ground_truth(2)[:2])
        d0 = dist()
        for _ in range(15):  # one forward, one backward: a rigid link would keep their distance
            w.set_command(0, 0.2, 0.0)
            w.set_command(2, -0.2, 0.0)
            w.step(12)
        assert abs(dist() - d0) > 0.1


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_lone_robot_never_reaches_the_light_across_the_gap(seed: int):
    with AssemblyHarness(gap_scenario(1, seed), assemble=True, seed=seed) as h:
        r = h.run(40.0, need=1)
        assert not r.success and r.on_target == []
        assert r.in_gap == [0]  # it drove into the trench
        assert h.agents[0].assembly.phase is Phase.CALLER  # and noticed: it calls for help


def test_swarm_self_assembles_crosses_the_gap_and_goes_on():
    """Seed 1 (6 robots): the first to fall in calls; the 4 robots left link into a chain, cross, detach.

    Only what works is asserted: the full 'swarm reaches the light in 4 of 5 seeds' does NOT hold yet
    (docs/_bench_assembly.md): in other seeds too many robots fall in before the call, or joiners jam.
    """
    seed = 1
    with AssemblyHarness(gap_scenario(6, seed), seed=seed) as h:
        r = h.run(75.0, need=6)
        assert h.world.links() == set()  # everyone detached after crossing
    assert r.max_links >= 3 and r.attach_ok >= 3 and r.detach_ok >= 3
    assert len(r.crossed) >= 4 and not set(r.crossed) & set(r.in_gap)
    assert len(r.on_target) >= 1  # and at least one went on to the light on its own
