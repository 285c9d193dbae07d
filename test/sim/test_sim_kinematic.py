"""End to end in the pure kinematic world: search, call, congregate, ring, stop; robustness to loss."""
import math

import numpy as np

from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.metrics.formation import (
    mean_speed,
    mean_velocity_magnitude,
    ordering_factor,
)
from collabots_ros.sim.kinematic import Disc, KinematicSwarm, KinematicParams, scatter

TOL_R, TOL_ANGLE = 0.08, 0.25  # m, rad (spacing for 8 robots is 0.785 rad)


def make_swarm(seed, n=8, world=None):
    rng = np.random.default_rng(seed)
    target = Disc(float(rng.uniform(-1.2, 1.2)), float(rng.uniform(-1.2, 1.2)), 0.35)
    starts = scatter(n, rng, 2.5, 0.08, [Disc(target.x, target.y, target.r + 0.5)])
    return KinematicSwarm(starts, target, seed=seed, world=world or KinematicParams())


def delta(sw):
    return ordering_factor(sw.positions(), (sw.target.x, sw.target.y), sw.true_ring_radius(), TOL_R, TOL_ANGLE)


def every_second(cond):
    return lambda sw: round(sw.t * 10) % 10 == 0 and cond(sw)


def formed_and_stopped(sw):
    # every robot stopped (max, not mean: one robot finishing its last 1 cm at 8 mm/s is not stopped)
    speeds = np.hypot(*np.asarray(sw.velocities()).T)
    return delta(sw) >= 0.8 and mean_speed(sw.velocities()) < 1e-3 and float(speeds.max()) < 1e-3


def test_eight_robots_form_a_perimeter_and_stop_in_most_seeds():
    ok = 0
    for seed in range(5):
        sw = make_swarm(seed)
        sw.run(250.0, stop=every_second(formed_and_stopped))
        if formed_and_stopped(sw):
            ok += 1
            assert mean_velocity_magnitude(sw.velocities()) < 1e-3  # the paper's |V| -> 0
            assert all(c.settled for c in sw.controllers)
            assert all(a.layer == 4 for a in sw.actions)
    assert ok >= 4


def test_nobody_is_called_before_a_target_is_probed():
    sw = make_swarm(2)
    sw.run(250.0, stop=every_second(formed_and_stopped))
    first = np.nanmin(sw.first_called)
    finder = int(np.nanargmin(sw.first_called))
    assert sw.controllers[finder].memory.probe.estimate is not None  # the first to know probed it
    cx, cy, r = sw.controllers[finder].memory.probe.estimate
    assert math.hypot(cx - sw.target.x, cy - sw.target.y) < 0.05 and abs(r - sw.target.r) < 0.05
    assert np.all(sw.first_called[np.arange(8) != finder] > first)


def test_removing_two_of_eight_still_ends_in_a_ring_of_the_rest():
    sw = make_swarm(0)
    sw.run(250.0, stop=every_second(formed_and_stopped))
    assert formed_and_stopped(sw)
    sw.remove(2)
    sw.remove(5)
    assert delta(sw) < 0.8  # spacing 2*pi/6 now expected: the old ring does not match it
    t = sw.t
    sw.run(t + 150.0, stop=every_second(formed_and_stopped))
    assert formed_and_stopped(sw) and len(sw.positions()) == 6


def test_isolated_robot_is_called_only_through_a_relay_chain():
    """Robot 0 starts on the disc's edge; 1 hears it; 2 (1.7 m further) hears only 1 (1.8 m radio)."""
    world = KinematicParams(comm_range=1.8, arena_half=4.0)
    target = Disc(-2.4, 0.0, 0.3)  # ring radius 0.48: every ring point is within 1.68 m of robot 1
    starts = np.array([[-2.12, 0.0, math.pi], [-1.2, 0.0, 0.0], [0.5, 0.0, 0.0]])
    prm = BehaviourParams(wander_speed=0.0, light_threshold=2.0)  # nobody moves unless called
    sw = KinematicSwarm(starts, target, params=prm, world=world, seed=1)
    sw.run(60.0, stop=lambda s: not np.isnan(s.first_called[2]))
    assert not np.isnan(sw.first_called[2])
    assert sw.first_called[0] < sw.first_called[1] < sw.first_called[2]
    # same chain, relaying disabled: robot 2 never hears the call
    sw = KinematicSwarm(starts, target, params=BehaviourParams(wander_speed=0.0, light_threshold=2.0, max_hops=0),
                        world=world, seed=1)
    sw.run(40.0)
    assert not np.isnan(sw.first_called[1]) and np.isnan(sw.first_called[2])


def test_a_stopped_robot_stays_as_a_body_no_message_explains():
    sw = make_swarm(0)
    sw.run(2.0)
    before = sw.bodies.pose[3, :2].copy()
    sw.stop(3)
    sw.run(sw.t + 3.0)
    assert 3 not in sw.running() and len(sw.positions()) == 8  # its controller is gone, its body is not
    assert np.allclose(sw.bodies.pose[3, :2], before, atol=0.03)
    assert all(n.robot_id != 3 for i in sw.running() for n in sw.controllers[i].memory.neighbours)  # silent
    # the others' rays still hit it: it is an obstacle, not a gap
    ranges = sw.bodies._ranges()
    near = [i for i in sw.running() if math.dist(sw.bodies.pose[i, :2], before) < 0.4]
    assert all(ranges[i].min() < 0.4 for i in near)
