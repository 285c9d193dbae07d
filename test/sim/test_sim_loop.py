"""The one simulation loop: delivery within comm_range one tick late, the controller's only inputs, removal."""
import math

import numpy as np

from collabots_ros.behaviour.controller import Controller
from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.behaviour.perception import Action, Advertised, ChirpOut, Perception
from collabots_ros.sim.kinematic import Disc, KinematicParams, KinematicWorld
from collabots_ros.sim.loop import Medium, SimLoop


def action(robot_id: int, chirp: bool = False) -> Action:
    chirps = [ChirpOut(kind=0, origin=robot_id, target_x=1.0, target_y=2.0, target_radius=0.3, strength=1.0,
                       hops=0, seq=7)] if chirp else []
    return Action(v=0.0, omega=0.0, layer=4, chirps=chirps,
                  state=Advertised(on_target=True, fitness=0.5, target_x=1.0, target_y=2.0, links=(3,)))


def test_medium_delivers_next_tick_within_range_never_to_the_sender():
    m = Medium(comm_range=1.0)
    where = {0: (0.0, 0.0), 1: (0.9, 0.0), 2: (1.2, 0.0)}
    assert all(heard == ({}, []) for heard in m.deliver([0, 1, 2], where).values())
    m.send(Perception(t=5.0, x=0.01, y=-0.02, yaw=0.0), 0, action(0, chirp=True))
    heard = m.deliver([0, 1, 2], where)
    states, chirps = heard[1]
    assert list(states) == [0] and states[0].stamp == 5.0 and (states[0].x, states[0].y) == (0.01, -0.02)
    assert states[0].on_target and states[0].links == (3,) and states[0].layer == 4  # from Action.state
    assert len(chirps) == 1 and chirps[0].sender == 0 and chirps[0].stamp == 5.0 and chirps[0].seq == 7
    assert heard[0] == ({}, []) and heard[2] == ({}, [])  # not to itself; 1.2 m is out of range
    again = m.deliver([0, 1, 2], where)
    assert list(again[1][0]) == [0] and again[1][1] == []  # the state stays heard (aged by its stamp), chirps once


def test_forgotten_robot_sends_nothing_more():
    m = Medium(comm_range=5.0)
    m.send(Perception(t=0.0, x=0.0, y=0.0, yaw=0.0), 0, action(0, chirp=True))
    m.forget(0)
    assert m.deliver([1], {0: (0.0, 0.0), 1: (1.0, 0.0)})[1] == ({}, [])


class Recording(Controller):
    """The real controller, keeping what it was given."""

    def step(self, p: Perception) -> Action:
        self.seen = p
        return super().step(p)


def test_loop_gives_controllers_their_noisy_sensors_and_heard_states_only():
    target = Disc(2.0, 0.0, 0.3)
    starts = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, math.pi], [0.0, 2.4, 0.0]])
    world = KinematicParams(comm_range=1.0, arena_half=3.0)
    bodies = KinematicWorld(starts, target, world, [], 0.08, 0.2, 1.5, np.random.default_rng(0))
    prm = BehaviourParams()
    ctl = {i: Recording(i, prm, np.random.default_rng(i)) for i in range(3)}
    loop = SimLoop(bodies, ctl, world.comm_range)
    loop.step()
    assert all(c.seen.neighbours == {} for c in ctl.values())  # nothing sent yet
    loop.step()
    p0 = ctl[0].seen
    assert set(p0.neighbours) == {1}  # robot 2 is 2.4 m away
    assert p0.neighbours[1].stamp == 0.0 and p0.t == world.dt  # sent last tick
    assert (p0.x, p0.y) != tuple(bodies.pose[0, :2])  # odometry, not ground truth
    assert p0.ranges.shape == (world.n_rays,) and p0.ranges.min() < 0.5  # robot 1 is seen by the rays
    loop.remove(1)
    bodies.remove(1)
    loop.step()
    loop.step()
    # only what it said before the tick it died in (the controller ages it out by the stamp)
    assert set(ctl[0].seen.neighbours) == {1} and ctl[0].seen.neighbours[1].stamp == 0.0
    assert 1 not in loop.actions and loop.ticks == 4
