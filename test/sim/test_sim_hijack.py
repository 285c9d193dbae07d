"""A fake sender on the radio of the kinematic swarm: chirps for a wrong target and an absurd meeting
point, from an id nobody hears and under a real robot's id from the wrong place. The swarm still rings
the real target, nobody adopts the fake one, and every fake is counted by reason."""
import math

import numpy as np

from collabots_ros.trust.plausibility import MapBounds
from collabots_ros.behaviour.perception import ChirpHeard, ChirpKind
from collabots_ros.metrics.formation import ordering_factor
from collabots_ros.sim.kinematic import Disc, KinematicSwarm, scatter

FAKE = (-1.6, 1.6)  # the attacker's target: inside the arena, far from the real one


def fake_chirps(t: float, seq: int) -> list[ChirpHeard]:
    def chirp(sender, kind, x, y, tx, ty, r):
        return ChirpHeard(sender=sender, origin=sender, kind=int(kind), x=x, y=y, target_x=tx, target_y=ty,
                          target_radius=r, strength=1.0, hops=0, seq=seq, stamp=t)
    return [chirp(900, ChirpKind.TARGET_FOUND, *FAKE, *FAKE, 0.35),  # nobody ever heard 900
            chirp(900, ChirpKind.ASSEMBLE, -1.0, 1.0, -406.0, 1.0, 0.0),
            chirp(3, ChirpKind.TARGET_FOUND, *FAKE, *FAKE, 0.35)]  # robot 3's id, not where robot 3 is


def test_fake_calls_are_rejected_and_the_real_target_is_ringed():
    rng = np.random.default_rng(0)
    target = Disc(float(rng.uniform(-1.2, 1.2)), float(rng.uniform(-1.2, 1.2)), 0.35)
    starts = scatter(8, rng, 2.5, 0.08, [Disc(target.x, target.y, target.r + 0.5)])
    sw = KinematicSwarm(starts, target, seed=0)
    for c in sw.controllers:
        c.relay.arena = MapBounds(-2.5, -2.5, 2.5, 2.5)  # what the robot node gives from arena_width/height
    deliver = sw.loop.medium.deliver

    def attacked(ids, where):  # the attacker's chirps reach every robot, every tick
        out = deliver(ids, where)
        seq = round(sw.t * 10) + 1
        return {rid: (heard, chirps + fake_chirps(sw.t, seq)) for rid, (heard, chirps) in out.items()}

    sw.loop.medium.deliver = attacked
    adopted_fake = False
    delta = 0.0
    while sw.t < 250.0 and delta < 0.8:
        sw.step()
        for c in sw.controllers:
            tgt = c.memory.target
            adopted_fake |= tgt is not None and math.hypot(tgt.x - FAKE[0], tgt.y - FAKE[1]) < 1.0
        if round(sw.t * 10) % 10 == 0:
            delta = ordering_factor(sw.positions(), (target.x, target.y), sw.true_ring_radius(), 0.08, 0.25)
    assert not adopted_fake
    assert delta >= 0.8, f"no ring of the real target by sim {sw.t:.0f} s (ordering factor {delta:.2f})"
    for c in sw.controllers:
        r = c.relay.rejected
        assert r.get("chirp sender not heard on /swarm/pose", 0) > 100  # 900's TARGET_FOUND and ASSEMBLE
        if c.robot_id != 3:
            assert r.get("chirp sender not where its RobotState says", 0) > 50  # the spoofed id 3
