"""Which chirps a robot trusts (behaviour.chirp): heard sender where it says, backed target, sane meeting
point; confirmation by two senders or the own ground sensor; the median of several origins."""
import math

import numpy as np
import pytest

from collabots_ros.behaviour.chirp import ChirpRelay
from collabots_ros.trust.plausibility import MapBounds
from collabots_ros.behaviour.controller import BehaviourParams, Controller
from collabots_ros.behaviour.perception import (
    ChirpHeard,
    ChirpKind,
    Neighbour,
    Perception,
)

P = BehaviourParams()
ARENA = MapBounds(0.0, 0.0, 8.0, 8.0)


def chirp(sender=5, origin=None, kind=ChirpKind.TARGET_FOUND, x=1.0, y=1.0, tx=2.0, ty=2.0, r=0.3, hops=0,
          seq=1, t=0.0):
    return ChirpHeard(sender=sender, origin=sender if origin is None else origin, kind=int(kind), x=x, y=y,
                      target_x=tx, target_y=ty, target_radius=r, strength=1.0, hops=hops, seq=seq, stamp=t)


def state(rid=5, x=1.0, y=1.0, tx=2.0, ty=2.0, t=0.0):
    return {rid: Neighbour(rid, x, y, stamp=t, target_x=tx, target_y=ty)}


def one(c, hood, arena=ARENA):
    relay = ChirpRelay(0, P, arena)
    out, tgt = relay.receive(0.0, [c], None, hood)
    return relay, out, tgt


@pytest.mark.parametrize("c,hood,reason", [
    (chirp(sender=900), state(), "chirp sender not heard on /swarm/pose"),
    (chirp(x=3.0), state(), "chirp sender not where its RobotState says"),
    (chirp(origin=7), state(), "hops-0 chirp not from its origin"),
    (chirp(tx=6.0, ty=6.0), state(), "target chirp not backed by the sender's RobotState"),
    (chirp(kind=ChirpKind.ASSEMBLE, tx=-406.0, ty=1.0, r=0.0), state(), "meeting point outside the arena"),
    (chirp(kind=ChirpKind.ASSEMBLE, tx=7.0, ty=7.0, r=0.0), state(), "meeting point far from the sender"),
])
def test_implausible_chirps_are_neither_used_nor_relayed_and_counted(c, hood, reason):
    relay, out, tgt = one(c, hood)
    assert out == [] and tgt is None and relay.assemble_calls == [] and relay.accepted == []
    assert relay.rejected == {reason: 1} and relay.fresh_rejections == [reason]


def test_a_plausible_call_is_used_and_relayed():
    relay, out, tgt = one(chirp(), state())
    assert len(out) == 1 and (tgt.x, tgt.y) == (2.0, 2.0) and relay.rejected == {}
    relay, out, _ = one(chirp(kind=ChirpKind.ASSEMBLE, tx=2.0, ty=1.0, r=0.0), state())
    assert len(out) == 1 and len(relay.assemble_calls) == 1


def test_a_sender_that_advertises_no_target_yet_is_held_back_not_rejected():
    relay, out, tgt = one(chirp(hops=1, origin=7), state(tx=math.nan, ty=math.nan))
    assert out == [] and tgt is None and relay.rejected == {} and relay.unbacked == 1
    out, tgt = relay.receive(0.2, [chirp(hops=1, origin=7, t=0.2)], None, state(t=0.2))  # backed now
    assert len(out) == 1 and tgt is not None


def test_one_sender_does_not_confirm_two_do():
    relay = ChirpRelay(0, P, ARENA)
    out, tgt = relay.receive(0.0, [chirp()], None, state())
    assert not tgt.confirmed and out[0].strength == pytest.approx(0.5 * P.chirp_decay)  # half strength
    hood = {**state(), **state(rid=6, x=1.5)}
    out, tgt = relay.receive(0.1, [chirp(sender=6, origin=5, x=1.5, hops=1, seq=2, t=0.1)], tgt, hood)
    assert tgt.confirmed and out[0].strength == pytest.approx(P.chirp_decay)


def test_estimates_of_several_origins_are_combined_by_their_median():
    relay = ChirpRelay(0, P, ARENA)
    hood, calls = {}, []
    for rid, tx in ((5, 2.0), (6, 2.1), (7, 2.25)):  # one of three far off inside the disc
        hood |= state(rid=rid, x=1.0 + 0.1 * rid, tx=tx)
        calls.append(chirp(sender=rid, x=1.0 + 0.1 * rid, tx=tx))
    _, tgt = relay.receive(0.0, calls, None, hood)
    assert tgt.x == pytest.approx(2.1)


def test_an_unconfirmed_call_is_approached_but_never_committed_nor_originated():
    c = Controller(0, P, np.random.default_rng(0), arena=ARENA)
    c.memory.on_ring = True
    p = Perception(t=0.0, x=1.0, y=1.0, yaw=0.0, chirps=[chirp()], neighbours=state())
    a = c.step(p)
    assert c.memory.target is not None and not c.memory.target.committed
    assert all(o.origin == 5 for o in a.chirps)  # its relay only, no own call
    c.step(Perception(t=P.chirp_ttl + 0.5, x=1.0, y=1.0, yaw=0.0, neighbours=state(t=P.chirp_ttl)))
    assert c.memory.target is None  # faded out with the calls


def test_the_own_ground_sensor_confirms():
    c = Controller(0, P, np.random.default_rng(0), arena=ARENA)
    c.step(Perception(t=0.0, x=1.0, y=1.0, yaw=0.0, chirps=[chirp()], neighbours=state()))
    c.step(Perception(t=0.1, x=2.1, y=2.0, yaw=0.0, on_target=True, neighbours=state(t=0.1)))
    assert c.memory.target.confirmed


def test_the_meeting_point_checks_know_every_assemble_kind():
    from collabots_ros.behaviour.perception import ASSEMBLE_KINDS
    from collabots_ros.trust.plausibility import MEETING_KINDS
    assert set(MEETING_KINDS) == {int(k) for k in ASSEMBLE_KINDS}
