"""Chirp relay, target fusion, the finder's probe, and the controller's wiring of them."""
import math

import numpy as np
import pytest

from collabots_ros.behaviour.chirp import ChirpRelay, TargetEstimate
from collabots_ros.behaviour.controller import BehaviourParams, Controller
from collabots_ros.behaviour.perception import (
    ChirpHeard,
    ChirpKind,
    Layer,
    Neighbour,
    Perception,
)
from collabots_ros.behaviour.layers.perimeter import ProbePhase, TargetProbe, diameter_estimate

P = BehaviourParams()


def heard(origin=7, seq=1, hops=0, strength=1.0, stamp=0.0, tx=1.0, ty=2.0, tr=0.3, kind=ChirpKind.COME_HITHER):
    return ChirpHeard(sender=origin, origin=origin, kind=int(kind), x=0.0, y=0.0, target_x=tx, target_y=ty,
                      target_radius=tr, strength=strength, hops=hops, seq=seq, stamp=stamp)


def test_relay_once_with_hops_and_decay():
    r = ChirpRelay(0, P)
    out, tgt = r.receive(0.1, [heard(hops=2, strength=0.5)], None)
    # 0.5 * chirp_decay, halved again: a call heard from one sender only is not confirmed
    assert len(out) == 1 and out[0].hops == 3 and out[0].strength == pytest.approx(0.2)
    assert (out[0].origin, out[0].seq, out[0].target_x) == (7, 1, 1.0)
    assert (tgt.x, tgt.y, tgt.radius) == (1.0, 2.0, 0.3)
    again, _ = r.receive(0.2, [heard(hops=1, strength=0.8)], tgt)  # same (origin, seq) by another path
    assert again == []
    newer, _ = r.receive(0.3, [heard(seq=2)], tgt)
    assert len(newer) == 1


def test_no_relay_beyond_max_hops_but_call_is_heard():
    r = ChirpRelay(0, BehaviourParams(max_hops=3))
    out, tgt = r.receive(0.0, [heard(hops=3)], None)
    assert out == [] and tgt is not None


def test_ignores_own_echo_stale_and_weak_chirps():
    r = ChirpRelay(7, BehaviourParams(min_strength=0.3))
    assert r.receive(0.0, [heard(origin=7)], None) == ([], None)
    assert r.receive(10.0, [heard(origin=1, stamp=0.0)], None) == ([], None)  # older than chirp_ttl
    assert r.receive(0.0, [heard(origin=2, strength=0.2)], None) == ([], None)


def test_assemble_chirps_are_relayed_and_kept_for_layer_5():
    r = ChirpRelay(0, P)
    out, tgt = r.receive(0.0, [heard(kind=ChirpKind.ASSEMBLE)], None)
    assert tgt is None and len(out) == 1 and len(r.assemble_calls) == 1


def test_own_chirp_is_periodic_with_fresh_seq():
    r = ChirpRelay(4, P)
    tgt = TargetEstimate(1.0, 1.0, 0.3, 0.0)
    first = r.own_chirp(0.0, tgt)
    assert first.hops == 0 and first.strength == 1.0 and first.origin == 4 and first.seq == 1
    assert r.own_chirp(0.5, tgt) is None
    assert r.own_chirp(1.0, tgt).seq == 2


def test_diameter_estimate_by_hand():
    assert diameter_estimate((0.0, 1.0), (0.0, -1.0)) == pytest.approx((0.0, 0.0, 1.0))
    with pytest.raises(ValueError):
        diameter_estimate((1.0, 1.0), (1.0, 1.0))


def drive_probe(cx, cy, r, x, y, yaw, dt=0.1, speed=0.1, t_end=120.0):
    """An ideal point robot obeying the probe's commands over a disc; returns the probe."""
    probe = TargetProbe(probe_timeout=60.0, probe_max_chord=3.0)
    inside = lambda px, py: math.hypot(px - cx, py - cy) < r
    t, started = 0.0, False
    while t < t_end:
        on = inside(x, y)
        if not started:
            if on:
                probe.start(t, x, y, yaw)
                started = True
            else:
                probe.observe(x, y, False)
                x, y = x + speed * dt * math.cos(yaw), y + speed * dt * math.sin(yaw)
                t += dt
                continue
        cmd = probe.update(t, x, y, on)
        if cmd is None:
            return probe
        kind, heading = cmd
        if kind == "goto":
            mx, my = probe.midpoint
            d = math.hypot(mx - x, my - y)
            step = min(speed * dt, d)
            x, y = x + step * (mx - x) / d, y + step * (my - y) / d
        else:
            yaw = heading
            x, y = x + speed * dt * math.cos(yaw), y + speed * dt * math.sin(yaw)
        t += dt
    return probe


@pytest.mark.parametrize("start,yaw", [((-2.0, 0.3), 0.0), ((0.5, -2.0), 1.5), ((1.5, 1.5), -2.35), ((-2.0, 0.5), 0.0)])
def test_probe_finds_centre_and_radius(start, yaw):
    probe = drive_probe(0.2, 0.1, 0.5, *start, yaw)
    assert probe.phase == ProbePhase.DONE
    cx, cy, r = probe.estimate
    assert math.hypot(cx - 0.2, cy - 0.1) < 0.03 and r == pytest.approx(0.5, abs=0.03)


def test_controller_wanders_then_answers_a_call_and_relays_it():
    c = Controller(3, P, np.random.default_rng(0))
    p = Perception(t=0.0, x=0.0, y=0.0, yaw=0.0, ranges=np.full(8, 1.0),
                   ray_angles=np.linspace(-math.pi, math.pi, 8, endpoint=False), range_max=1.0)
    a = c.step(p)
    assert a.layer == Layer.WANDER and a.chirps == []
    p.t, p.chirps = 0.1, [heard(origin=9, hops=0, stamp=0.0, tx=3.0, ty=0.0, tr=0.3)]
    p.neighbours = {9: Neighbour(9, 0.0, 0.0, stamp=0.1, target_x=3.0, target_y=0.0)}  # the caller, heard
    a = c.step(p)
    assert a.layer == Layer.CONGREGATE
    assert [(o.origin, o.hops) for o in a.chirps] == [(9, 1)]
    assert a.state.target_x == 3.0 and math.isnan(a.state.perimeter_angle)
    assert a.state.target_radius == 0.3 and a.state.target_known  # what RobotState.target_radius carries
    p.t, p.chirps = 0.2, []
    assert c.step(p).chirps == []  # relayed once only, and not a caller while congregating
    p.t = 0.2 + P.chirp_ttl + 0.1
    assert c.step(p).layer in (Layer.WANDER, Layer.GUIDED)  # the call faded out
    assert c.memory.target is None


def test_controller_becomes_finder_on_the_disc():
    c = Controller(1, P, np.random.default_rng(0))
    rays = {"ranges": np.full(8, 1.0), "ray_angles": np.linspace(-math.pi, math.pi, 8, endpoint=False), "range_max": 1.0}
    c.step(Perception(t=0.0, x=-0.6, y=0.0, yaw=0.0, **rays))
    a = c.step(Perception(t=0.1, x=-0.49, y=0.0, yaw=0.0, on_target=True, **rays))
    assert a.layer == Layer.PERIMETER and a.v > 0 and a.state.on_target
    assert c.memory.probe.phase == ProbePhase.CHORD


def test_relay_chain_calls_an_isolated_robot_only_through_a_relay():
    """A calls; B hears A; C hears only B. C learns the target from B's relay (hops 1)."""
    def run(max_hops):
        prm = BehaviourParams(max_hops=max_hops)
        ctl = {k: Controller(i, prm, np.random.default_rng(i)) for i, k in enumerate("ABC")}
        ctl["A"].memory.target = TargetEstimate(0.0, 0.0, 0.3, 0.0, committed=True)  # A found the disc
        links = {"A": ["B"], "B": ["A", "C"], "C": ["B"]}  # who hears whom
        pos = {"A": (0.4, 0.0), "B": (2.0, 0.0), "C": (4.0, 0.0)}
        inbox = {k: [] for k in ctl}
        states = {k: {} for k in ctl}  # the RobotStates each robot heard last tick
        called_at, hops = {}, {}
        for k in range(30):
            t = 0.1 * k
            outbox = {}
            for name, c in ctl.items():
                p = Perception(t=t, x=pos[name][0], y=pos[name][1], yaw=0.0, chirps=inbox[name],
                               neighbours=states[name])
                a = c.step(p)
                outbox[name] = a.chirps
                for rx in links[name]:
                    states[rx][c.robot_id] = Neighbour(c.robot_id, *pos[name], stamp=t, target_x=a.state.target_x,
                                                       target_y=a.state.target_y)
                if c.memory.target is not None and name not in called_at:
                    called_at[name] = t
                    hops[name] = min((h.hops for h in inbox[name]), default=None)
            inbox = {k2: [] for k2 in ctl}
            for sender, outs in outbox.items():
                for o in outs:
                    for rx in links[sender]:
                        inbox[rx].append(ChirpHeard(
                            sender=ctl[sender].robot_id, origin=o.origin, kind=o.kind, x=pos[sender][0],
                            y=pos[sender][1], target_x=o.target_x, target_y=o.target_y,
                            target_radius=o.target_radius, strength=o.strength, hops=o.hops, seq=o.seq,
                            stamp=t))
        return called_at, hops

    called_at, hops = run(max_hops=5)
    assert called_at["A"] == 0.0 and called_at["B"] == pytest.approx(0.1) and called_at["C"] == pytest.approx(0.2)
    assert hops["B"] == 0 and hops["C"] == 1
    called_at, _ = run(max_hops=0)
    assert "B" in called_at and "C" not in called_at


def _copy(sender, hops=1, strength=0.8, seq=1, stamp=0.0):
    c = heard(origin=7, seq=seq, hops=hops, strength=strength, stamp=stamp)
    c.sender = sender
    return c


def _due(robot_id, params, seq=1):
    from collabots_ros.behaviour.chirp import backoff_fraction
    return params.relay_backoff * backoff_fraction(robot_id, 7, seq)


def test_a_call_is_relayed_once_after_its_back_off_when_few_pass_it_on():
    prm = BehaviourParams(relay_suppress=3)
    r = ChirpRelay(0, prm)
    due = _due(0, prm)
    out, _ = r.receive(0.0, [heard()], None)
    assert out == [] or due == 0.0
    out, _ = r.receive(due / 2, [_copy(11)], None)  # a second robot passes it on: 2 of 3
    assert out == [] or due == 0.0
    out, _ = r.receive(due + 1e-6, [], None)
    assert len(out) == 1 and out[0].hops == 1 and r.relayed == 1 and r.suppressed == 0
    assert r.receive(due + 0.1, [_copy(12)], None)[0] == []  # never twice


def test_a_call_heard_from_relay_suppress_robots_during_the_back_off_is_not_relayed():
    prm = BehaviourParams(relay_backoff=1.0, relay_suppress=3)
    rid = next(i for i in range(50) if _due(i, prm) > 0.5)  # a robot whose turn comes late in the back-off
    r = ChirpRelay(rid, prm)
    r.receive(0.0, [heard()], None)
    r.receive(0.1, [_copy(11), _copy(11)], None)  # the same robot twice counts once
    out, _ = r.receive(0.2, [_copy(12)], None)
    assert out == []
    out, _ = r.receive(1.0, [], None)
    assert out == [] and r.suppressed == 1 and r.relayed == 0 and not r.pending


def test_a_stronger_copy_during_the_back_off_is_the_one_relayed():
    prm = BehaviourParams(relay_backoff=1.0, relay_suppress=5)
    r = ChirpRelay(0, prm)
    r.receive(0.0, [_copy(11, hops=3, strength=0.4)], None)
    r.receive(0.1, [heard(hops=0, strength=1.0)], None)  # the origin itself, heard late
    out, _ = r.receive(1.0, [], None)
    assert len(out) == 1 and out[0].hops == 1 and out[0].strength == pytest.approx(0.8)  # from the origin's copy


def test_without_suppression_every_robot_relays_at_once():
    r = ChirpRelay(0, BehaviourParams(relay_backoff=1.0))  # relay_suppress 0, the default
    out, _ = r.receive(0.0, [heard()], None)
    assert len(out) == 1 and r.relayed == 1


def test_back_offs_spread_over_robots_and_calls():
    from collabots_ros.behaviour.chirp import backoff_fraction
    f = [backoff_fraction(i, o, s) for i in range(20) for o in range(5) for s in range(10)]
    assert all(0.0 <= x < 1.0 for x in f)
    assert len(set(f)) > 0.99 * len(f) and 0.4 < sum(f) / len(f) < 0.6
    assert min(f) < 0.05 and max(f) > 0.95
