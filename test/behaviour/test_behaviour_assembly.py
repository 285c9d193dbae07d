"""Layer 5 (self-assembly) state machine, pure: hand-built Perceptions, no physics."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from collabots_ros.behaviour.assembly import (
    AssemblyNeighbour,
    AssemblyParams,
    Call,
    LightSlope,
    Phase,
    SelfAssembly,
    circular_mean,
)
from collabots_ros.behaviour.assembly.detect import pushing_speed
from collabots_ros.behaviour.assembly.layer import MEET_MARGIN, RAMP_MEET_MARGIN
from collabots_ros.behaviour.assembly.phases import LipScan
from collabots_ros.behaviour.layers.shared import Memory
from collabots_ros.trust.plausibility import MapBounds
from collabots_ros.behaviour.perception import (
    ChirpHeard,
    ChirpKind,
    Layer,
    Neighbour,
    Perception,
)


def perc(t: float, x: float, y: float, yaw: float = 0.0, light: float = 0.1, chirps=None) -> Perception:
    return Perception(t=t, x=x, y=y, yaw=yaw, light=light, chirps=list(chirps or []))


def call(origin: int, mx: float, my: float, seq: int = 1, t: float = 0.0) -> ChirpHeard:
    return ChirpHeard(sender=origin, origin=origin, kind=int(ChirpKind.ASSEMBLE), x=0.0, y=0.0, target_x=mx,
                      target_y=my, target_radius=0.0, strength=1.0, hops=0, seq=seq, stamp=t)


def test_params_reject_bad_values_naming_the_key():
    with pytest.raises(ValueError, match="chain_min"):
        AssemblyParams(chain_min=1)
    with pytest.raises(ValueError, match="stuck_time"):
        AssemblyParams(stuck_time=0.0)
    with pytest.raises(ValueError, match="contact_range"):
        AssemblyParams(contact_range=0.1)


def test_circular_mean_wraps_across_pi():
    assert circular_mean([math.pi - 0.1, -math.pi + 0.1]) == pytest.approx(math.pi, abs=1e-9) or \
        circular_mean([math.pi - 0.1, -math.pi + 0.1]) == pytest.approx(-math.pi, abs=1e-9)
    assert circular_mean([0.0, math.pi / 2], [1.0, 1.0]) == pytest.approx(math.pi / 4)
    assert math.isnan(circular_mean([]))


def test_light_slope_recovers_a_plane_gradient():
    rng = np.random.default_rng(1)
    s = LightSlope(window=10.0)
    g_true = np.array([0.3, -0.1])
    for k in range(60):
        xy = rng.uniform(-0.5, 0.5, 2)
        s.add(k * 0.1, xy[0], xy[1], 0.2 + float(g_true @ xy))
    g = s.gradient(6.0)
    # ridge 0.05 over 60 samples of variance 1/12 each axis: shrink factor 5/(5+0.05)
    assert g == pytest.approx(g_true * (5.0 / 5.05), rel=0.05)
    assert s.heading(6.0) == pytest.approx(math.atan2(-0.1, 0.3), abs=0.05)


def test_blocked_robot_calls_with_meeting_point_behind_it():
    a, m = SelfAssembly(0, AssemblyParams()), Memory(robot_id=0)
    t, x = 0.0, 1.0
    while t < 1.6:  # travelling at 0.2 m/s along +x
        assert a.propose(perc(t, x, 1.5), m) is None
        t, x = t + 0.1, x + 0.02
    while t < 4.0:  # then no progress at all
        a.propose(perc(t, x, 1.5), m)
        t += 0.1
    assert a.phase is Phase.CALLER
    assert a.outbox == [] or a.outbox[0].kind == ChirpKind.ASSEMBLE
    out = []
    for _ in range(12):
        a.propose(perc(t, x, 1.5), m)
        out += a.outbox
        t += 0.1
    assert out and out[0].kind == ChirpKind.ASSEMBLE and out[0].origin == 0
    assert (out[0].target_x, out[0].target_y) == pytest.approx((x - a.params.meet_back, 1.5))
    assert len(out) in (1, 2)  # one chirp per chirp_period (1 s) over 1.2 s


def test_robot_blocked_by_a_heard_robot_does_not_call():
    a, m = SelfAssembly(0), Memory(robot_id=0)
    m.neighbours = [AssemblyNeighbour(robot_id=1, x=1.5, y=1.5)]
    t, x = 0.0, 1.0
    while t < 1.6:
        a.propose(perc(t, x, 1.5), m)
        t, x = t + 0.1, x + 0.02
    while t < 4.0:
        a.propose(perc(t, 1.32, 1.5), m)  # the neighbour sits 0.18 m ahead
        t += 0.1
    assert a.phase is Phase.IDLE


def test_hearing_a_call_goes_to_the_meeting_point_and_seeds_there():
    a, m = SelfAssembly(3), Memory(robot_id=3)
    w = a.propose(perc(0.0, 1.0, 1.0, yaw=0.0, chirps=[call(7, 2.0, 1.0)]), m)
    assert a.phase is Phase.GOTO and w is not None and w.v > 0 and w.omega == pytest.approx(0.0)
    w = a.propose(perc(0.1, 1.0, 1.0, yaw=math.pi / 2), m)  # M is to its right: turn clockwise
    assert w.omega < 0
    w = a.propose(perc(0.2, 2.0, 1.0, yaw=0.3), m)  # at M, nobody else: seed
    assert a.phase is Phase.MEMBER and math.isfinite(a.heading_vote)
    assert a.advertised() == ((), a.heading_vote)


def test_lowest_origin_call_wins_until_linked():
    a, m = SelfAssembly(3), Memory(robot_id=3)
    a.propose(perc(0.0, 1.0, 1.0, chirps=[call(7, 2.0, 1.0)]), m)
    a.propose(perc(0.1, 1.0, 1.0, chirps=[call(5, 2.0, 2.0)]), m)
    assert a.call.origin == 5
    a.links.add(9)
    a.phase = Phase.MEMBER
    a.propose(perc(0.2, 1.0, 1.0, chirps=[call(2, 0.5, 0.5)]), m)
    assert a.call.origin == 5  # linked robots stay with their chain


def test_joiner_docks_behind_the_tail_and_requests_a_link():
    prm = AssemblyParams()
    a, m = SelfAssembly(4, prm), Memory(robot_id=4)
    seed = AssemblyNeighbour(robot_id=1, x=2.0, y=1.0, layer=int(Layer.ASSEMBLY), heading_vote=0.0, stamp=0.0)
    m.neighbours = [seed]
    a.propose(perc(0.0, 1.0, 1.0, chirps=[call(7, 2.0, 1.0)]), m)
    gap = 2 * prm.robot_radius + 0.005
    sx = 2.0 - gap - prm.dock_standoff  # staging point on the axis, behind the tail
    a.propose(perc(0.1, sx, 1.0, yaw=0.0), m)
    assert a.phase is Phase.DOCK and a.dock_target == 1
    w = a.propose(perc(0.2, sx + 0.1, 1.0, yaw=0.0), m)
    assert w.v == pytest.approx(prm.dock_speed) and a.link_requests == []
    a.propose(perc(0.3, 2.0 - 0.17, 1.0, yaw=0.0), m)  # in contact range (0.17 <= 0.18)
    assert a.link_requests == [(1, True)]
    a.propose(perc(0.4, 2.0 - 0.17, 1.0, yaw=0.0), m)
    assert a.link_requests == []  # retried only after link_retry
    a.link_result(1, True, True)
    assert a.phase is Phase.MEMBER and a.links == {1} and a.heading_vote == pytest.approx(0.0)
    assert a.advertised()[0] == (1,)


def test_tail_learns_the_link_from_the_joiners_advertisement_and_drops_it_when_silent():
    prm = AssemblyParams(link_ttl=1.0)
    a, m = SelfAssembly(1, prm), Memory(robot_id=1)
    a.phase, a.heading_vote = Phase.MEMBER, 0.0
    a.call = None
    m.neighbours = [AssemblyNeighbour(robot_id=4, x=1.83, y=1.0, links=(1,), heading_vote=0.0, stamp=0.0)]
    a.propose(perc(0.0, 2.0, 1.0), m)
    assert a.links == {4}
    m.neighbours = []  # robot 4 was removed
    a.propose(perc(0.5, 2.0, 1.0), m)
    assert a.links == {4}
    a.propose(perc(1.6, 2.0, 1.0), m)
    assert a.links == set() and (4, False) in a.link_requests


def test_heading_vote_is_a_consensus_of_linked_neighbours():
    prm = AssemblyParams(vote_self=0.0)
    a, m = SelfAssembly(1, prm), Memory(robot_id=1)
    a.phase, a.heading_vote, a.links = Phase.MEMBER, 0.0, {2, 3}
    a._link_heard = {2: 0.0, 3: 0.0}
    m.neighbours = [AssemblyNeighbour(robot_id=2, x=1.8, y=1.0, links=(1,), heading_vote=0.4, stamp=0.0),
                    AssemblyNeighbour(robot_id=3, x=2.2, y=1.0, links=(1,), heading_vote=0.2, stamp=0.0)]
    a._links_seen = {2, 3}
    a.propose(perc(0.1, 2.0, 1.0), m)
    assert a.heading_vote == pytest.approx(circular_mean([0.0, 0.4, 0.2]))


def test_chain_sets_off_at_chain_length_and_releases_past_the_line():
    prm = AssemblyParams(chain_length=3, chain_min=2, vote_self=0.0)
    a, m = SelfAssembly(1, prm), Memory(robot_id=1)
    a.propose(perc(0.0, 2.0, 1.0, chirps=[call(7, 2.0, 1.0)]), m)  # seeds at M = (2, 1)
    assert a.phase is Phase.MEMBER
    a.heading_vote, a.links, a._links_seen = 0.0, {2}, {2}
    m.neighbours = [AssemblyNeighbour(robot_id=2, x=1.83, y=1.0, links=(1, 3), heading_vote=0.0, stamp=0.1),
                    AssemblyNeighbour(robot_id=3, x=1.66, y=1.0, links=(2,), heading_vote=0.0, stamp=0.1)]
    w = a.propose(perc(0.2, 2.0, 1.0), m)
    assert a.phase is Phase.CROSS and w.v == pytest.approx(prm.chain_speed)
    line = 2.0 + prm.meet_back + prm.pass_margin  # the rear-most member must pass this
    m.neighbours = [replace(nb, x=nb.x + line - 1.66 - 0.01) for nb in m.neighbours]  # Neighbours are frozen
    a.propose(perc(0.3, 2.0 + line - 1.66 - 0.01, 1.0), m)
    assert a.phase is Phase.CROSS
    m.neighbours = [replace(nb, x=nb.x + 0.02) for nb in m.neighbours]  # Neighbours are frozen
    a.propose(perc(0.4, 2.0 + line - 1.66 + 0.01, 1.0), m)
    assert a.phase is Phase.RELEASE
    a.propose(perc(0.5, 3.0, 1.0), m)
    assert (2, False) in a.link_requests
    a.link_result(2, False, True)
    assert a.propose(perc(0.6, 3.0, 1.0), m) is None and a.phase is Phase.DONE
    assert 7 in a.served
    a.propose(perc(0.7, 3.0, 1.0, chirps=[call(7, 2.0, 1.0, seq=9)]), m)
    assert a.phase is Phase.DONE  # the call it crossed for is not answered again


def test_plugs_into_the_controller_as_layer_5():
    from collabots_ros.behaviour.controller import BehaviourParams, Controller
    s = SelfAssembly(0)
    c = Controller(0, BehaviourParams(), np.random.default_rng(0), assembly=s)
    act = c.step(Perception(t=0.0, x=1.0, y=1.0, yaw=0.0, ranges=np.full(8, 1.0),
                            ray_angles=np.linspace(0, 2 * math.pi, 8, endpoint=False),
                            chirps=[call(7, 2.0, 1.0)], neighbours={7: Neighbour(7, 0.0, 0.0)}))
    assert act.layer == Layer.ASSEMBLY and act.v > 0  # the caller is heard where its chirp says
    assert s.phase is Phase.GOTO


def cliff_perc(t: float, x: float, drop: float, yaw: float = 0.0, chirps=None) -> Perception:
    return Perception(t=t, x=x, y=1.5, yaw=yaw, light=0.1, cliff=drop, chirps=list(chirps or []))


def test_cliff_guard_stops_forward_motion_before_a_drop():
    a, m = SelfAssembly(0), Memory(robot_id=0)
    assert a.propose(cliff_perc(0.0, 1.0, 0.001), m) is None  # flat floor: layer 5 stays silent
    w = a.propose(cliff_perc(0.1, 1.0, 0.05), m)  # a drop ahead: layer 5 speaks, and stops the wheels
    assert w is not None and w.v == 0.0 and a.phase is Phase.IDLE


def at_lip(a: SelfAssembly, m: Memory, t: float, x: float, yaw: float, normal: float = 0.0,
           lip: float = 0.1, until_calling: bool = True) -> tuple[float, float, list]:
    """Hold the robot at a straight lip `lip` m ahead of its centre along `normal`, turning it as layer 5
    asks (the cliff sensor 0.12 m ahead reads a drop when its point lies beyond the lip); -> (t, yaw, outbox)."""
    out = []
    while t < 30.0:
        over = 0.12 * math.cos(yaw - normal) > lip
        w = a.propose(cliff_perc(t, x, 0.05 if over else 0.0, yaw=yaw), m)
        out += a.outbox
        if w is not None:
            yaw += w.omega * 0.1
        t += 0.1
        if until_calling and a.calling:
            break
    return t, yaw, out


def test_robot_held_at_a_lip_scans_for_the_normal_calls_then_answers_its_own_call():
    prm = AssemblyParams()
    a, m = SelfAssembly(2, prm), Memory(robot_id=2)
    t, x, yaw = 0.0, 1.0, 0.4  # arrives 23 deg off the lip's normal (+x)
    while t < 2.0:  # travelling on flat floor
        a.propose(cliff_perc(t, x, 0.0, yaw=yaw), m)
        t, x = t + 0.1, x + 0.02
    while t < 2.0 + prm.stuck_time - 0.15:  # held at the lip, not yet long enough
        w = a.propose(cliff_perc(t, x, 0.05, yaw=yaw), m)
        assert a.phase is Phase.IDLE and w.v == 0.0
        t += 0.1
    for _ in range(3):
        a.propose(cliff_perc(t, x, 0.05, yaw=yaw), m)
        t += 0.1
    assert a.phase is Phase.SCAN and not a.calling  # it turns in place before it calls
    t, yaw, out = at_lip(a, m, t, x, yaw)
    assert a.calling and a.phase is Phase.GOTO  # not stranded: it goes to its own meeting point
    t, yaw, more = at_lip(a, m, t, x, yaw, until_calling=False) if not out else (t, yaw, [])
    out += more
    assert out and out[0].kind == ChirpKind.ASSEMBLE and out[0].origin == 2
    # the way across is the lip's normal (within the scan's few degrees), not the arrival heading
    assert a.call.crossing == pytest.approx(0.0, abs=0.08)
    assert (out[0].target_x, out[0].target_y) == pytest.approx((x - prm.meet_back, 1.5), abs=0.1)


def test_lip_scan_that_never_finds_the_floor_times_out_on_the_heading():
    a, m = SelfAssembly(2), Memory(robot_id=2)
    a.phase, a.scan = Phase.SCAN, LipScan(0.0, 0.3)
    t = 0.0
    while a.phase is Phase.SCAN and t < 20.0:  # the yaw never changes: a stuck turn
        a.propose(cliff_perc(t, 1.0, 0.05, yaw=0.3), m)
        t += 0.1
    assert a.calling and a.call.crossing == pytest.approx(0.3) and 11.5 < t < 13.0


def test_drop_without_progress_needs_the_light_ahead():
    a, m = SelfAssembly(2), Memory(robot_id=2)
    for k in range(40):  # the light grows towards -x: the drop ahead (+x) is not on the way
        a.slope.add(k * 0.05, 1.0 - 0.01 * k, 1.5 + 0.01 * (k % 5), 0.1 + 0.001 * k)
    t = 2.0
    while t < 6.0:
        a.propose(cliff_perc(t, 1.0, 0.05), m)
        t += 0.1
    assert not a.calling and a.phase is Phase.IDLE


def test_a_robot_that_crossed_calls_at_the_next_lip_but_not_back_over_the_one_behind_it():
    def held(a, m, light_towards):
        for k in range(40):  # the light grows along light_towards (+1: +x, the way on; -1: back); 0.1 at the lip
            x, y = 4.2 + 0.01 * k, 1.4 + 0.05 * (k % 5)
            a.slope.add(k * 0.05, x, y, 0.1 + 0.1 * light_towards * (x - 4.6))
        t = 2.0
        while t < 6.0 and a.phase is Phase.DONE:
            a.propose(cliff_perc(t, 4.6, 0.05), m)  # held at a lip ahead (+x), no progress
            t += 0.1
    a, m = SelfAssembly(2), Memory(robot_id=2)
    a.phase, a.served = Phase.DONE, {7: (1.6, 1.5)}  # crossed the first trench for robot 7's call
    held(a, m, +1)
    assert a.phase is Phase.SCAN  # the next trench: it finds the lip's normal, then calls
    b, mb = SelfAssembly(3), Memory(robot_id=3)
    b.phase, b.served = Phase.DONE, {7: (1.6, 1.5)}
    held(b, mb, -1)
    assert b.phase is Phase.DONE and not b.calling  # the lip it crossed lies behind it: no call


def test_a_meeting_point_behind_a_wall_is_moved_inside_the_arena_the_robot_knows():
    # seen in the harness (gap_two seed 2): a lip scanned 0.3 m from the south wall gave a normal 0.25 rad
    # off, M = lip - meet_back n came out at y = -0.04, behind the wall; every joiner stayed in GOTO
    from collabots_ros.behaviour.assembly.layer import MEET_MARGIN
    p = Perception(t=1.0, x=2.25, y=0.31, yaw=0.25, light=0.1)
    free = SelfAssembly(2)
    free.become_caller(p, stranded=False, across=0.25)
    assert free.call.my < 0.0  # without an arena: straight behind the lip
    walled = SelfAssembly(2, arena=MapBounds(0.0, 0.0, 6.0, 3.0))
    walled.become_caller(p, stranded=False, across=0.25)
    assert walled.call.my == pytest.approx(MEET_MARGIN) and walled.call.mx == pytest.approx(free.call.mx)
    assert walled.call.crossing == pytest.approx(0.25)  # the way across is still the lip's normal
    assert walled.inside(3.0, 1.5) == (3.0, 1.5) and walled.inside(9.0, 5.0) == (6.0 - MEET_MARGIN, 3.0 - MEET_MARGIN)


def _moving_chain(t: float) -> list[Neighbour]:
    """Three linked members of robot 1's chain at M = (1.4, 1.5), driving east at 0.2 m/s."""
    ids = (1, 2, 3)
    return [AssemblyNeighbour(robot_id=r, x=1.4 + 0.17 * k, y=1.5, vx=0.2, heading_vote=0.0, layer=int(Layer.ASSEMBLY),
                              links=tuple(o for o in ids if abs(o - r) == 1), stamp=t) for k, r in enumerate(ids)]


@pytest.mark.parametrize("x, y, moves", [(2.1, 1.55, True),    # ahead of the head, in its corridor: out of the way
                                         (2.1, 2.1, False),    # ahead but well beside it: waits
                                         (0.9, 1.5, False)])   # behind the tail: the chain drives away from it
def test_a_joiner_in_the_way_of_a_chain_that_drives_off_moves_out_sideways(x, y, moves):
    a, m = SelfAssembly(9, arena=MapBounds(0.0, 0.0, 6.0, 3.0)), Memory(robot_id=9)
    a.propose(perc(0.0, x, y, chirps=[call(1, 1.4, 1.5)]), m)
    m.neighbours = _moving_chain(0.1)
    w = a.propose(perc(0.1, x, y), m)
    assert a.phase is Phase.GOTO
    if not moves:
        assert (w.v, w.omega) == (0.0, 0.0)
        return
    assert w.v == 0.0 and w.omega > 0.0  # turns left first: the chain's axis lies just right of it
    w = a.propose(perc(0.2, x, y, yaw=math.pi / 2), m)
    assert w.v > 0.0  # then drives out, north, away from the chain's corridor


def test_a_linked_pair_that_is_bumped_does_not_set_off_but_a_chain_of_chain_min_does():
    prm = AssemblyParams(chain_length=5, chain_min=3, join_wait=100.0)
    for size, goes in ((2, False), (3, True)):
        a, m = SelfAssembly(1, prm), Memory(robot_id=1)
        a.propose(perc(0.0, 1.4, 1.5, chirps=[call(7, 1.4, 1.5)]), m)
        a.heading_vote, a.links, a._links_seen, a.last_joiner = 0.0, {2}, {2}, 0.0
        m.neighbours = [AssemblyNeighbour(robot_id=2, x=1.57, y=1.5, vx=0.1, heading_vote=0.0, layer=int(Layer.ASSEMBLY),
                                          links=(1, 3) if size == 3 else (1,), stamp=0.1)]
        if size == 3:
            m.neighbours.append(AssemblyNeighbour(robot_id=3, x=1.74, y=1.5, heading_vote=0.0, layer=int(Layer.ASSEMBLY),
                                                  links=(2,), stamp=0.1))
        a.propose(perc(0.2, 1.4, 1.5), m)
        assert (a.phase is Phase.CROSS) is goes, size


def test_a_caller_hearing_a_lower_origin_call_stops_calling_and_joins_it():
    a, m = SelfAssembly(5), Memory(robot_id=5)
    t = 0.0
    while t < 1.0:
        a.propose(cliff_perc(t, 1.0 + t * 0.2, 0.0), m)
        t += 0.1
    t, _, _ = at_lip(a, m, t, 1.2, 0.0)
    assert a.calling and a.call.origin == 5
    lower = call(1, 0.0, 1.5)
    lower.x, lower.y = 1.3, 1.6  # the caller 1.3 m from its M: crossing direction ~ +x
    a.propose(cliff_perc(t, 1.2, 0.05, chirps=[lower]), m)
    assert not a.calling and a.call.origin == 1 and a.outbox == []
    assert a.call.crossing == pytest.approx(math.atan2(0.1, 1.3))


def test_controller_hooks_publish_calls_links_and_skip_protection_while_docking():
    from collabots_ros.behaviour.controller import BehaviourParams, Controller
    s = SelfAssembly(0)
    c = Controller(0, BehaviourParams(), np.random.default_rng(0), assembly=s)
    rays = np.linspace(0, 2 * math.pi, 8, endpoint=False)
    p = Perception(t=0.0, x=1.0, y=1.0, yaw=0.0, ranges=np.full(8, 1.0), ray_angles=rays)
    act = c.step(p)
    assert act.state.links == () and math.isnan(act.state.heading_vote)
    s.calling, s.call = True, Call(0, 0.0, 1.0, 0.0)
    s.phase, s.called_at = Phase.GOTO, 0.0
    act = c.step(Perception(t=0.1, x=1.0, y=1.0, yaw=math.pi, ranges=np.full(8, 1.0), ray_angles=rays))
    assert [ch.kind for ch in act.chirps] == [int(ChirpKind.ASSEMBLE)]
    # docking: a robot in contact ahead (0.17 m, centre) would make protection stop it; layer 5 bypasses
    s.phase, s.dock_target, s.calling = Phase.DOCK, 1, False
    s.links, s.heading_vote = {1}, 0.25
    end = Neighbour(robot_id=1, x=1.3, y=1.0, layer=int(Layer.ASSEMBLY), stamp=0.2, heading_vote=0.0, links=(0,))
    near = np.full(8, 1.0)
    near[0] = 0.1
    s.phase = Phase.CROSS
    s.cross_start = 0.2
    act = c.step(Perception(t=0.2, x=1.0, y=1.0, yaw=0.0, ranges=near, ray_angles=rays, neighbours={1: end}))
    assert act.layer == Layer.ASSEMBLY and act.v == pytest.approx(s.params.chain_speed)
    assert act.state.links == (1,) and math.isfinite(act.state.heading_vote)
    s.phase = Phase.GOTO  # the same scene in a protected phase is stopped by layer 0's filter
    s.links, s.call = set(), Call(7, 3.0, 1.0, 0.2)
    act = c.step(Perception(t=0.3, x=1.0, y=1.0, yaw=0.0, ranges=near, ray_angles=rays))
    assert act.layer == Layer.ASSEMBLY and act.v == pytest.approx(0.0)


def test_a_stalled_chain_backs_off_and_a_chain_that_gives_up_detaches_off_the_trench():
    prm = AssemblyParams(chain_length=2, chain_min=2, vote_self=0.0, cross_timeout=10.0, back_time=2.0)
    a, m = SelfAssembly(1, prm), Memory(robot_id=1)
    a.propose(perc(0.0, 2.0, 1.0, chirps=[call(7, 2.0, 1.0)]), m)  # seeds at M = (2, 1)
    a.heading_vote, a.links, a._links_seen = 0.0, {2}, {2}
    nb = AssemblyNeighbour(robot_id=2, x=1.83, y=1.0, links=(1,), heading_vote=0.0, stamp=0.0)
    m.neighbours = [nb]
    t, x, speeds = 0.1, 2.0, []
    while t < 4.0:  # driving, then stuck at x = 2.5 (the lead against the far lip)
        x = min(2.5, x + 0.02)
        m.neighbours = [replace(nb, x=x - 0.17, stamp=t)]
        w = a.propose(perc(t, x, 1.0), m)
        speeds.append(w.v)
        t += 0.1
    assert a.phase is Phase.CROSS and speeds[0] > 0
    while t < 7.0:
        w = a.propose(perc(t, 2.5, 1.0), m)
        speeds.append(w.v)
        t += 0.1
    assert min(speeds) == pytest.approx(-prm.chain_speed)  # stalled: it reversed
    released = None
    while t < 16.0:
        w = a.propose(perc(t, 2.5, 1.0), m)
        if a.phase is Phase.RELEASE and released is None:
            released = t
        t += 0.1
    assert released is not None and released > 10.0 + prm.back_time - 0.15  # backed off before detaching
    assert (2, False) in a.link_requests or a.links == {2}
    a.link_result(2, False, True)
    a.propose(perc(t, 2.5, 1.0), m)
    assert a.phase is Phase.IDLE and 7 not in a.served  # not across: free to call or join again


def test_a_chain_that_backed_off_drives_on_before_it_can_stall_again():
    # a window spanning the turn from reversing to driving nets no progress: judged a stall, it made the
    # chain back off again and again, each time 0.4 m back for 0.15 m on, walking it away from the trench
    prm = AssemblyParams(chain_length=2, chain_min=2, vote_self=0.0)
    a, m = SelfAssembly(1, prm), Memory(robot_id=1)
    a.propose(perc(0.0, 2.0, 1.0, chirps=[call(7, 2.0, 1.0)]), m)  # seeds at M = (2, 1)
    a.heading_vote, a.links, a._links_seen = 0.0, {2}, {2}
    nb = AssemblyNeighbour(robot_id=2, x=1.83, y=1.0, links=(1,), heading_vote=0.0, stamp=0.0)
    m.neighbours = [nb]
    t, x, v, lowest, reversals = 0.1, 2.0, 0.0, math.inf, 0
    while t < 30.0:  # the chain moves as commanded, the far lip holds it at x = 2.5
        x = min(2.5, x + v * 0.1)
        m.neighbours = [replace(nb, x=x - 0.17, stamp=t)]
        w = a.propose(perc(t, x, 1.0), m)
        reversals += v >= 0 > w.v
        v = w.v
        if t > 3.0:
            lowest = min(lowest, x)
        t += 0.1
    assert a.phase is Phase.CROSS and reversals >= 2  # it does back off a stall, more than once
    assert lowest >= 2.5 - prm.back_time * prm.chain_speed - 0.03, lowest  # and always drives back to the lip


def test_heard_light_samples_sit_where_the_reading_was_taken():
    """The robot node's RobotState carries fitness at (best_x, best_y); the harness's at the robot itself."""
    a, m = SelfAssembly(0), Memory(robot_id=0)
    for k in range(12):  # robot 1 stands at (1, 1) but reports readings taken along +y
        m.neighbours = [Neighbour(robot_id=1, x=1.0, y=1.0, stamp=0.1 * k, fitness=0.1 + 0.02 * k,
                                  best_x=2.0 + 0.01 * (k % 3), best_y=1.0 + 0.1 * k)]
        a.propose(perc(0.1 * k, 0.0, 0.0, light=math.nan), m)  # own reading left out: only the heard ones
    assert a.slope.heading(1.2) == pytest.approx(math.pi / 2, abs=0.35)


# -- ramps: a hinged chain ---------------------------------------------------------------------------------
def ramp_perc(t: float, x: float, ahead: float = 0.5, cliff: float = 0.0, chirps=None, y: float = 1.5) -> Perception:
    """Driving along +x with a cliff sensor reading `cliff` and 8 proximity rays, the front three reading `ahead`."""
    angles = np.arange(8) * math.pi / 4
    ranges = np.full(8, 0.5)
    ranges[[0, 1, 7]] = ahead
    return Perception(t=t, x=x, y=y, yaw=0.0, light=0.1, cliff=cliff, ranges=ranges, ray_angles=angles,
                      range_max=0.5, chirps=list(chirps or []))


def push_into(a: SelfAssembly, m: Memory, v: float = 0.2, ahead: float = 0.5, cliff: float = 0.0,
              until: float = 4.0, y: float = 1.5) -> float:
    """Travel along +x at 0.2 m/s for 1.6 s, then stay put while the controller keeps commanding v."""
    t, x = 0.0, 1.0
    while t < until:
        moving = t < 1.6
        m.commanded_v = 0.2 if moving else v
        a.propose(ramp_perc(t, x, ahead, cliff, y=y), m)
        t, x = t + 0.1, x + (0.02 if moving else 0.0)
    return x


def test_a_robot_held_without_a_drop_while_driving_calls_for_a_hinged_chain_just_behind_it():
    prm = AssemblyParams()
    a, m = SelfAssembly(0, prm), Memory(robot_id=0)
    x = push_into(a, m)
    assert a.phase is Phase.GOTO and a.call is not None and a.call.hinged and a.hinged
    assert (a.call.mx, a.call.my) == pytest.approx((x - prm.ramp_meet_back, 1.5))
    out = []
    for k in range(12):
        a.propose(ramp_perc(4.0 + 0.1 * k, x), m)
        out += a.outbox
    assert out and out[0].kind == ChirpKind.ASSEMBLE_HINGED


@pytest.mark.parametrize("v, ahead, cliff, why", [
    (0.0, 0.5, 0.0, "the controller stopped it"),
    (0.2, 0.2, 0.0, "a wall in front"),
    (0.2, 0.5, 0.05, "a drop: a lip, not a ramp"),
])
def test_no_ramp_call_when_stopped_facing_a_wall_or_at_a_drop(v, ahead, cliff, why):
    a, m = SelfAssembly(0), Memory(robot_id=0)
    push_into(a, m, v=v, ahead=ahead, cliff=cliff)
    assert a.call is None or not a.call.hinged, why


@pytest.mark.parametrize("v, calls", [
    (0.1 * math.cos(0.5), True),  # the search layer's floor (pso_min_speed) half a radian off its heading
    (0.06, True),  # just above pushing_speed: 0.09 m in stuck_time on the flat, twice stuck_progress
    (0.04, False),  # 0.06 m: a robot that slow could have been creeping, not held
])
def test_a_robot_held_while_commanded_above_pushing_speed_calls_whatever_layer_drives_it(v, calls):
    prm = AssemblyParams()
    assert pushing_speed(prm) == pytest.approx(2.0 * prm.stuck_progress / prm.stuck_time)
    a, m = SelfAssembly(0, prm), Memory(robot_id=0)
    push_into(a, m, v=v)
    assert (a.call is not None and a.call.hinged) is calls


def _crossing_hinged_chain(prm: AssemblyParams) -> tuple[SelfAssembly, Memory]:
    a, m = SelfAssembly(1, prm), Memory(robot_id=1)
    a.call = Call(7, 2.0, 1.0, 0.0, crossing=0.0, hinged=True)
    a.phase, a.heading_vote, a.links, a._links_seen = Phase.MEMBER, 0.0, {2}, {2}
    m.neighbours = [AssemblyNeighbour(robot_id=2, x=1.83, y=1.0, links=(1,), heading_vote=0.0, stamp=0.0)]
    a.propose(perc(0.0, 2.0, 1.0), m)
    assert a.phase is Phase.CROSS
    return a, m


def test_a_hinged_chain_held_on_the_ramp_takes_on_a_joiner_and_its_clock_restarts():
    prm = AssemblyParams(ramp_chain_length=2, cross_timeout=10.0, vote_self=0.0)
    a, m = _crossing_hinged_chain(prm)
    t = 0.1
    while t < 8.0:  # held on the ramp: no progress at all, and it keeps pushing (no back-off)
        w = a.propose(perc(t, 2.0, 1.0), m)
        assert a.phase is Phase.CROSS and w.v == pytest.approx(prm.chain_speed)
        t += 0.1
    # a third robot docks at the tail: the chain is 3 now
    m.neighbours = [AssemblyNeighbour(robot_id=2, x=1.83, y=1.0, links=(1, 3), heading_vote=0.0, stamp=t),
                    AssemblyNeighbour(robot_id=3, x=1.66, y=1.0, links=(2,), heading_vote=0.0, stamp=t)]
    grown = t
    while t < grown + prm.cross_timeout - 0.2:  # past the first clock's 10 s: still pushing
        a.propose(perc(t, 2.0, 1.0), m)
        assert a.phase is Phase.CROSS, f"gave up at {t:.1f} s"
        t += 0.1
    while t < grown + prm.cross_timeout + prm.back_time + 0.5 and a.phase is Phase.CROSS:
        a.propose(perc(t, 2.0, 1.0), m)
        t += 0.1
    assert a.phase is Phase.RELEASE  # nobody more came: cross_timeout after the last joiner it gives up


def test_a_held_hinged_chain_gives_up_cross_timeout_after_setting_off_if_nobody_joins():
    prm = AssemblyParams(ramp_chain_length=2, cross_timeout=10.0, vote_self=0.0)
    a, m = _crossing_hinged_chain(prm)
    t = 0.1
    while a.phase is Phase.CROSS and t < 20.0:
        a.propose(perc(t, 2.0, 1.0), m)
        t += 0.1
    assert a.phase is Phase.RELEASE and prm.cross_timeout + prm.back_time - 0.2 < t < prm.cross_timeout + prm.back_time + 0.5


def test_a_hinged_call_is_heard_as_one_and_its_joiners_dock_at_the_tail_end_only():
    prm = AssemblyParams()
    a, m = SelfAssembly(4, prm), Memory(robot_id=4)
    hinged = ChirpHeard(sender=7, origin=7, kind=int(ChirpKind.ASSEMBLE_HINGED), x=2.4, y=1.0, target_x=2.0,
                        target_y=1.0, target_radius=0.0, strength=1.0, hops=0, seq=1, stamp=0.0)
    chain = [AssemblyNeighbour(robot_id=r, x=2.0 - 0.17 * k, y=1.0, layer=int(Layer.ASSEMBLY), heading_vote=0.0,
                               links=(), stamp=0.0) for k, r in enumerate((1, 2))]
    m.neighbours = chain
    a.propose(perc(0.0, 2.3, 1.0, chirps=[hinged]), m)  # nearer the head (uphill) than the tail
    # a ramp's M may have been moved off a wall, so M -> caller is not taken as the way up: the chain's votes are
    assert a.hinged and math.isnan(a.call.crossing)
    gap = 2 * prm.robot_radius + 0.005
    sx = 1.83 - gap - prm.dock_standoff  # the staging point behind the tail
    a.propose(perc(0.1, sx, 1.0, yaw=0.0), m)
    assert a.phase is Phase.DOCK and a.dock_target == 2
    g = AssemblyParams()
    rigid = SelfAssembly(5, g)
    mm = Memory(robot_id=5, neighbours=chain)
    rigid.propose(perc(0.0, 2.3, 1.0, chirps=[call(7, 2.0, 1.0)]), mm)
    sx_head = 2.0 + gap + g.dock_standoff
    rigid.propose(perc(0.1, sx_head, 1.0, yaw=math.pi), mm)
    assert rigid.phase is Phase.DOCK and rigid.dock_target == 1  # a gap's joiner may dock at the head


def test_a_hinged_chain_waits_for_ramp_chain_length_and_lets_go_past_ramp_pass():
    prm = AssemblyParams(ramp_chain_length=4, chain_length=3, chain_min=2, vote_self=0.0)
    a, m = SelfAssembly(1, prm), Memory(robot_id=1)
    a.call = Call(7, 2.0, 1.0, 0.0, crossing=0.0, hinged=True)
    a.phase, a.heading_vote, a.links, a._links_seen = Phase.MEMBER, 0.0, {2}, {2}
    a.last_joiner = -100.0  # nobody heard joining for long: a gap's chain of chain_min would go now
    m.neighbours = [AssemblyNeighbour(robot_id=2, x=1.83, y=1.0, links=(1, 3), heading_vote=0.0, stamp=0.1),
                    AssemblyNeighbour(robot_id=3, x=1.66, y=1.0, links=(2,), heading_vote=0.0, stamp=0.1)]
    a.propose(perc(0.2, 2.0, 1.0), m)
    assert a.phase is Phase.MEMBER  # 3 < ramp_chain_length
    m.neighbours[1] = AssemblyNeighbour(robot_id=3, x=1.66, y=1.0, links=(2, 4), heading_vote=0.0, stamp=0.2)
    m.neighbours.append(AssemblyNeighbour(robot_id=4, x=1.49, y=1.0, links=(3,), heading_vote=0.0, stamp=0.2))
    a.propose(perc(0.3, 2.0, 1.0), m)
    assert a.phase is Phase.CROSS
    line = 2.0 + prm.ramp_meet_back + prm.ramp_pass  # the rear-most member must pass this
    shift = line - 1.49 - 0.01
    m.neighbours = [replace(nb, x=nb.x + shift) for nb in m.neighbours]  # Neighbours are frozen
    a.propose(perc(0.4, 2.0 + shift, 1.0), m)
    assert a.phase is Phase.CROSS  # 1 cm short of ramp_meet_back + ramp_pass past M
    m.neighbours = [replace(nb, x=nb.x + 0.02) for nb in m.neighbours]  # Neighbours are frozen
    a.propose(perc(0.5, 2.0 + shift + 0.02, 1.0), m)
    assert a.phase is Phase.RELEASE


def test_a_ramp_call_beside_a_wall_meets_well_inside_the_arena():
    """A hinged chain grown beside the wall scraped it on the ramp and turned: its M keeps 0.6 m off the walls
    (a gap's keeps MEET_MARGIN, 0.25 m: a gap may lie in a corridor)."""
    a, m = SelfAssembly(0, AssemblyParams(), MapBounds(0.0, 0.0, 6.0, 3.0)), Memory(robot_id=0)
    x = push_into(a, m, y=2.85)
    assert a.call is not None and a.call.hinged
    assert (a.call.mx, a.call.my) == pytest.approx((x - a.params.ramp_meet_back, 3.0 - RAMP_MEET_MARGIN))
    assert RAMP_MEET_MARGIN > MEET_MARGIN


@pytest.mark.parametrize("nx, ny, calls", [(1.32, 1.69, True), (1.5, 1.5, False)])
def test_a_robot_at_the_foot_beside_another_calls_but_one_behind_another_does_not(nx, ny, calls):
    """Robots reach the foot side by side: only a heard robot ahead explains a stop, and no travel just before
    is needed (a robot pushing at the foot since long still calls once it is free to)."""
    a, m = SelfAssembly(0), Memory(robot_id=0)
    m.neighbours = [AssemblyNeighbour(robot_id=1, x=nx, y=ny, stamp=0.0)]
    t = 0.0
    while t < 3.0:  # pushing at x = 1.32 all along: never travelled within the window
        m.commanded_v = 0.2
        a.propose(ramp_perc(t, 1.32), m)
        t += 0.1
    assert (a.call is not None and a.call.hinged) is calls


def test_a_robot_that_crossed_does_not_go_back_for_a_call_behind_it_but_answers_one_ahead():
    a, m = SelfAssembly(3), Memory(robot_id=3)
    a.phase, a.crossed_heading = Phase.DONE, 0.0  # it crossed along +x
    a.propose(perc(0.0, 4.0, 1.5, chirps=[call(8, 2.3, 1.2)]), m)  # a call from below the ramp
    assert a.phase is Phase.DONE and a.call is None
    a.propose(perc(0.1, 4.0, 1.5, chirps=[call(9, 5.0, 1.5)]), m)  # the next trench, ahead
    assert a.phase is Phase.GOTO and a.call.origin == 9
