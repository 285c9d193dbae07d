"""Each layer, the protection filter and the suppression logic as pure unit tests."""
import math

import numpy as np
import pytest

from collabots_ros.behaviour.chirp import TargetEstimate
from collabots_ros.behaviour.controller import Controller
from collabots_ros.behaviour.layers.avoid import AvoidLayer, protect
from collabots_ros.behaviour.layers.congregate import CongregateLayer
from collabots_ros.behaviour.layers.guided import GuidedSearchLayer
from collabots_ros.behaviour.layers.perimeter import PerimeterLayer, ring_gaps, ring_velocity
from collabots_ros.behaviour.layers.shared import Memory, arbitrate
from collabots_ros.behaviour.layers.steering import Wish, ring_radius, steer, wrap
from collabots_ros.behaviour.layers.wander import WanderLayer
from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.behaviour.perception import Layer, Neighbour, Perception

P = BehaviourParams()


def percept(x=0.0, y=0.0, yaw=0.0, t=0.0, ranges=None, light=0.0, **kw):
    angles = np.linspace(-math.pi, math.pi, 16, endpoint=False)
    rng = np.full(16, 0.5) if ranges is None else np.asarray(ranges, float)
    return Perception(t=t, x=x, y=y, yaw=yaw, ranges=rng, ray_angles=angles, range_max=0.5, light=light, **kw)


def with_ray(bearing, rng):
    r = np.full(16, 0.5)
    r[round((bearing + math.pi) / (2 * math.pi / 16)) % 16] = rng
    return r


def test_arbitrate_highest_speaking_layer_wins():
    w1, w3 = Wish(0.1, 0.0), Wish(0.2, 0.5)
    assert arbitrate([(0, None), (1, w1), (2, None), (3, w3), (4, None)]) == (3, w3)
    assert arbitrate([(0, None), (1, w1)]) == (1, w1)
    assert arbitrate([(0, None), (5, None)]) == (0, Wish(0.0, 0.0))


def test_steer_forward_and_reverse():
    w = steer(0.1, 0.0, 0.0, P)
    assert w.v == pytest.approx(0.1) and w.omega == pytest.approx(0.0)
    back = steer(-0.1, 0.0, 0.0, P, reverse=True)
    assert back.v == pytest.approx(-0.1) and back.omega == pytest.approx(0.0, abs=1e-9)
    turn = steer(0.0, 0.1, 0.0, P, reverse=False)  # 90 deg left: rotate, no forward speed
    assert turn.v == pytest.approx(0.0, abs=1e-12) and turn.omega == pytest.approx(P.max_omega)


def test_protect_scales_speed_by_clearance():
    m = Memory(0)
    free = protect(Wish(0.2, 0.0), percept(), m, P)
    assert free == Wish(0.2, 0.0)
    # ray straight ahead: range 0.08 + 0.09 => clearance 0.09; scale (0.09-0.03)/(0.15-0.03) = 0.5
    half = protect(Wish(0.2, 0.0), percept(ranges=with_ray(0.0, 0.17)), m, P)
    assert half.v == pytest.approx(0.1)
    assert half.omega != 0.0  # turns away
    stop = protect(Wish(0.2, 0.0), percept(ranges=with_ray(0.0, 0.1)), m, P)
    assert stop.v == 0.0
    behind = protect(Wish(0.2, 0.0), percept(ranges=with_ray(math.pi, 0.1)), m, P)
    assert behind == Wish(0.2, 0.0)  # not in the direction of travel
    still = protect(Wish(0.0, 0.0), percept(ranges=with_ray(0.0, 0.09)), m, P)
    assert still == Wish(0.0, 0.0)  # a stopped robot stays stopped


def test_protect_uses_heard_neighbours_and_reverse():
    m = Memory(0, neighbours=[Neighbour(robot_id=1, x=0.25, y=0.0)])  # clearance 0.25 - 0.16 = 0.09
    assert protect(Wish(0.2, 0.0), percept(), m, P).v == pytest.approx(0.1)
    rear = protect(Wish(-0.2, 0.0), percept(ranges=with_ray(-math.pi, 0.1)), Memory(0), P)
    assert rear.v == 0.0


def test_avoid_layer_speaks_only_when_close():
    a = AvoidLayer(P)
    assert a.propose(percept(), Memory(0)) is None
    w = a.propose(percept(ranges=with_ray(0.0, 0.1)), Memory(0))
    assert w is not None and w.v < 0  # backs straight away from an obstacle ahead


def test_wander_always_speaks_and_turns_away_when_blocked():
    w = WanderLayer(P, np.random.default_rng(1))
    wish = w.propose(percept(), Memory(0))
    assert wish is not None and 0.0 <= wish.v <= P.wander_speed
    w.heading = 0.0
    w.run_left = 10.0
    w.propose(percept(ranges=with_ray(0.0, 0.12), t=0.1), Memory(0))
    assert abs(wrap(w.heading)) > math.pi / 2  # new run points away from the obstacle


def test_levy_run_lengths_are_bounded_and_heavy_tailed():
    w = WanderLayer(P, np.random.default_rng(2))
    runs = []
    for _ in range(2000):
        w._tumble(0.0, math.pi)
        runs.append(w.run_left)
    runs = np.array(runs)
    assert runs.min() >= P.wander_min_run and runs.max() <= P.wander_max_run
    # Pareto(mu=1.5): P(l > 2 l_min) = 2^-1.5 = 0.354
    assert np.mean(runs > 2 * P.wander_min_run) == pytest.approx(2 ** -1.5, abs=0.04)


def test_guided_search_silent_in_the_dark_and_follows_the_swarm_best():
    g = GuidedSearchLayer(P, np.random.default_rng(3))
    assert g.propose(percept(light=0.01), Memory(0)) is None
    m = Memory(0, n_best=(np.array([3.0, 0.0]), 0.9))
    vel = None
    for k in range(9):  # within pso_patience of the last improvement
        wish = g.propose(percept(light=0.3, t=k * P.pso_period, yaw=0.0), m)
        vel = g.velocity
    assert wish is not None and wish.v > 0.0
    assert vel[0] > 0 and abs(vel[1]) < vel[0]  # pulled toward n_best at +x
    assert np.linalg.norm(vel) <= P.pso_v_max + 1e-9
    # no improvement for longer than pso_patience: hands over to wander
    assert g.propose(percept(light=0.3, t=9 * P.pso_period + 10.0), m) is None


def test_congregate_heads_for_the_nearest_ring_point():
    c = CongregateLayer(P)
    assert c.propose(percept(x=3.0), Memory(0)) is None
    m = Memory(0, target=TargetEstimate(1.0, 0.0, 0.2, 0.0))
    w = c.propose(percept(x=3.0, yaw=math.pi), m)
    assert w.v == pytest.approx(P.congregate_speed) and w.omega == pytest.approx(0.0, abs=1e-9)
    assert ring_radius(m.target, P) == pytest.approx(0.2 + 0.08 + 0.3)  # target + robot radius + ring_margin


def test_congregate_waits_near_a_probing_neighbour():
    c = CongregateLayer(P)
    claimant = Neighbour(robot_id=1, x=0.0, y=0.0, on_target=True)
    far = c.propose(percept(x=2.0), Memory(0, claimant=claimant))
    assert far == Wish(0.0, 0.0)
    near = c.propose(percept(x=0.3, yaw=0.0), Memory(0, claimant=claimant))
    assert near.v > 0  # moves away (+x) from the claimant


def test_ring_gaps_and_velocity_by_hand():
    assert ring_gaps(0.0, []) == (2 * math.pi, 2 * math.pi)
    ccw, cw = ring_gaps(0.0, [1.0, -0.5, 3.0])
    assert ccw == pytest.approx(1.0) and cw == pytest.approx(0.5)
    # on ring at angle 0, R = 1: radial 0; tangential err = 0.5 * 1 * (1.0 - 0.5) = 0.25 (ccw = +y)
    vx, vy, e_r, e_t = ring_velocity(1.0, 0.0, 1.0, [1.0, -0.5], 1.0, 0.8)
    assert (e_r, e_t) == pytest.approx((0.0, 0.25))
    assert (vx, vy) == pytest.approx((0.0, 0.2))
    # outside the ring by 0.1, neighbours symmetric: pure inward radial motion
    vx, vy, e_r, e_t = ring_velocity(0.0, 1.1, 1.0, [math.pi / 2 + 1, math.pi / 2 - 1], 1.0, 0.8)
    assert e_t == pytest.approx(0.0, abs=1e-12) and (vx, vy) == pytest.approx((0.0, -0.1))


def test_perimeter_settles_stops_and_wakes_up():
    layer = PerimeterLayer(P)
    tgt = TargetEstimate(0.0, 0.0, 0.3, 0.0, committed=True)
    R = ring_radius(tgt, P)
    opposite = Neighbour(robot_id=1, x=-R, y=0.0, stamp=0.0)
    m = Memory(0, target=tgt, neighbours=[opposite])
    w = layer.propose(percept(x=R, y=0.0), m)
    assert w == Wish(0.0, 0.0) and m.settled and m.on_ring
    assert m.perimeter_angle == pytest.approx(0.0)
    # a newcomer at +0.5 rad: gaps 0.5 ccw vs pi cw -> move clockwise (-y at angle 0)
    m.neighbours.append(Neighbour(robot_id=2, x=R * math.cos(0.5), y=R * math.sin(0.5)))
    w = layer.propose(percept(x=R, y=0.0, yaw=-math.pi / 2), m)
    assert not m.settled and w.v > 0
    # far from the ring: not this layer's business
    assert layer.propose(percept(x=5.0), Memory(0, target=tgt)) is None


def test_without_assembly_the_controller_has_layers_0_to_4():
    c = Controller(0, P, np.random.default_rng(0))
    assert c.assembly is None and [int(layer.layer) for layer in c.layers] == [0, 1, 2, 3, 4]


def test_params_validate_names_the_bad_parameter():
    BehaviourParams().validate()
    with pytest.raises(ValueError, match="max_speed"):
        BehaviourParams(max_speed=0.0).validate()
    with pytest.raises(ValueError, match="stop_distance"):
        BehaviourParams(stop_distance=0.2).validate()
    with pytest.raises(ValueError, match="chirp_decay"):
        BehaviourParams(chirp_decay=1.5).validate()
    with pytest.raises(ValueError, match="max_hops"):
        BehaviourParams(max_hops=-1).validate()
    with pytest.raises(ValueError, match="perimeter_radius"):
        BehaviourParams(perimeter_radius=0.01).validate()


def test_a_waiter_never_waits_on_the_disc():
    c = CongregateLayer(P)
    claimant = Neighbour(robot_id=1, x=0.0, y=0.0, on_target=True)
    # beyond yield_distance but on the disc (a disc wider than yield_distance): keep moving away
    w = c.propose(percept(x=0.9, yaw=0.0, on_target=True), Memory(0, claimant=claimant))
    assert w.v > 0.0
    assert c.propose(percept(x=0.9, yaw=0.0), Memory(0, claimant=claimant)) == Wish(0.0, 0.0)


def test_turning_in_place_has_a_floor_on_the_turn_rate():
    from collabots_ros.behaviour.layers.steering import MIN_TURN_RATE, steer_heading
    w = steer_heading(-0.15, 0.1, 0.0, P, align=0.1)  # k e = 0.3 rad/s would stall a body
    assert w.v == 0.0 and w.omega == pytest.approx(-MIN_TURN_RATE)
    assert steer_heading(1.0, 0.1, 0.0, P, align=0.1).omega == pytest.approx(P.max_omega)  # 2.0 clipped


def test_circle_fit_recovers_a_disc_from_noisy_boundary_points():
    from collabots_ros.behaviour.layers.perimeter import circle_fit
    rng = np.random.default_rng(3)
    ang = rng.uniform(0, 2 * math.pi, 8)
    pts = [(1.0 + 0.4 * math.cos(a) + rng.normal(0, 0.01), 2.0 + 0.4 * math.sin(a) + rng.normal(0, 0.01))
           for a in ang]
    cx, cy, r = circle_fit(pts)
    assert math.hypot(cx - 1.0, cy - 2.0) < 0.03 and abs(r - 0.4) < 0.03
    with pytest.raises(ValueError):
        circle_fit(pts[:2])
    with pytest.raises(ValueError):  # a few centimetres of arc pin nothing down
        circle_fit([(1.4, 2.0), (1.399, 2.01), (1.398, 2.02)])


def test_probe_falls_back_to_the_boundary_fit_after_failed_legs():
    from collabots_ros.behaviour.layers.perimeter import ProbePhase, TargetProbe
    probe = TargetProbe(probe_timeout=40.0, probe_max_chord=3.0)
    for k, a in enumerate(np.linspace(0, 2 * math.pi, 9)[:-1]):  # crossings seen while being pushed about
        inside, outside = (0.35 * math.cos(a), 0.35 * math.sin(a)), (0.45 * math.cos(a), 0.45 * math.sin(a))
        probe.observe(*outside, False)
        probe.observe(*inside, True)
    probe.phase = ProbePhase.CHORD
    probe._retry(1.0, 0.0, 0.0, True)
    assert probe.phase != ProbePhase.DONE  # one failed leg: retry
    probe._retry(2.0, 0.0, 0.0, True)
    assert probe.phase == ProbePhase.DONE
    cx, cy, r = probe.estimate
    assert math.hypot(cx, cy) < 0.02 and abs(r - 0.4) < 0.02


def test_a_probe_leg_held_past_its_timeout_is_retried_on_a_new_heading():
    from collabots_ros.behaviour.layers.perimeter import ProbePhase, TargetProbe
    probe = TargetProbe(probe_timeout=40.0, probe_max_chord=3.0)
    probe.observe(-0.5, 0.0, False)
    probe.start(0.0, -0.38, 0.0, 0.0)  # entered heading +x, then held where it is (a body it cannot see)
    headings = []
    for k in range(1, 1000):
        cmd = probe.update(0.1 * k, -0.3, 0.0, True)
        if cmd is not None and cmd[0] == "heading" and (not headings or abs(cmd[1] - headings[-1]) > 1e-9):
            headings.append(cmd[1])
    assert probe.retries >= 2 and probe.phase != ProbePhase.IDLE
    # each timeout turns the way: pi plus 2 x retry_turn, alternating sides; never the held heading again
    assert len(headings) >= 3 and all(abs(math.remainder(b - a, 2 * math.pi)) > 1.0
                                      for a, b in zip(headings, headings[1:]))


def test_a_re_entering_chord_that_misses_the_disc_aims_back_at_it():
    from collabots_ros.behaviour.layers.perimeter import CHORD_MISS, ProbePhase, TargetProbe
    probe = TargetProbe(probe_timeout=40.0, probe_max_chord=3.0)
    probe.observe(0.0, 0.0, True)
    probe.start_inside(0.0, 0.0)  # disc of 0.4 m round the origin, leaving along +x
    probe.update(0.1, 0.35, 0.0, True)
    cmd = probe.update(0.2, 0.45, 0.0, False)  # out: turned round to re-enter
    assert probe.phase == ProbePhase.CHORD and abs(math.remainder(cmd[1] - math.pi, 2 * math.pi)) < 1e-9
    # the turn did not bring it back (a near-tangent exit): it drifts off north-east, never on the disc
    for k in range(1, 10):
        cmd = probe.update(0.2 + 0.1 * k, 0.45 + 0.05 * k, 0.05 * k, False)
        if math.hypot(0.45 + 0.05 * k - probe.p1[0], 0.05 * k - probe.p1[1]) > CHORD_MISS:
            x, y = 0.45 + 0.05 * k, 0.05 * k
            back = math.atan2(probe.last_on[1] - y, probe.last_on[0] - x)
            assert abs(math.remainder(cmd[1] - back, 2 * math.pi)) < 1e-9  # heads for the last point on the disc
            break
    else:
        raise AssertionError("never went past CHORD_MISS")


def test_a_probe_under_way_goes_on_for_an_arrival_and_stops_for_a_lower_id_prober():
    from collabots_ros.behaviour.layers.perimeter import TargetProbe
    layer = PerimeterLayer(P)

    def probing(neighbour):
        m = Memory(3, probe=TargetProbe(probe_timeout=P.probe_timeout, probe_max_chord=P.probe_max_chord))
        layer.propose(percept(x=0.0, t=0.0, on_target=True), m)  # on the disc, nobody else: starts its probe
        assert m.probing
        m.neighbours = [neighbour]
        m.claimant = neighbour
        layer.propose(percept(x=0.01, t=0.1, on_target=True), m)
        return m.probing

    # a lower id that only rolled onto the disc (guided search, no estimate) waits for this probe's call
    assert probing(Neighbour(robot_id=1, x=0.2, y=0.0, on_target=True, layer=int(Layer.GUIDED)))
    # a lower id probing too (both started at once): the lower id goes on, this one makes room
    assert not probing(Neighbour(robot_id=1, x=0.2, y=0.0, on_target=True, layer=int(Layer.PERIMETER)))
    # a higher id probing: this one goes on
    assert probing(Neighbour(robot_id=5, x=0.2, y=0.0, on_target=True, layer=int(Layer.PERIMETER)))


# --- a dead robot in the way to the ring (Detour) ------------------------------------------------------------
RING_TGT = TargetEstimate(0.0, 0.0, 0.4, 0.0, committed=True)  # ring radius 0.78


def ring_pair(R):
    """Two heard robots on the ring at +-120 deg: a robot at angle 0 has equal gaps (no spreading term)."""
    return [Neighbour(robot_id=i, x=R * math.cos(a), y=R * math.sin(a)) for i, a in ((1, 2.1), (2, -2.1))]


def test_a_ray_hit_on_a_heard_neighbour_is_explained_and_one_elsewhere_is_not():
    from collabots_ros.behaviour.layers.shared import unexplained
    ranges = with_ray(0.0, 0.2)
    assert [h[0] for h in unexplained(percept(ranges=ranges), Memory(0), P)] == [8]
    heard = Memory(0, neighbours=[Neighbour(robot_id=1, x=0.28, y=0.0)])  # its surface at 0.2 m
    assert unexplained(percept(ranges=ranges), heard, P) == []


def test_a_body_blocks_but_a_wall_is_too_wide_to_go_round():
    from collabots_ros.behaviour.layers.shared import blocking_body
    body = blocking_body(percept(ranges=with_ray(0.0, 0.16)), Memory(0), P, 0.0)
    assert body == pytest.approx((0.16, 0.0))
    assert blocking_body(percept(ranges=with_ray(0.0, 0.16)), Memory(0), P, math.pi / 2) is None  # not that way
    assert blocking_body(percept(ranges=with_ray(0.0, 0.3)), Memory(0), P, 0.0) is None  # not close yet
    wall = np.full(16, 0.5)
    for k, a in ((6, -0.785), (7, -0.393), (8, 0.0), (9, 0.393), (10, 0.785)):
        wall[k] = 0.17 / math.cos(a)  # a flat face 0.17 m ahead
    assert blocking_body(percept(ranges=wall), Memory(0), P, 0.0) is None
    # pressed against a wall, 8 rays 45 deg apart: three hits close together, but on a line
    angles8 = np.linspace(-math.pi, math.pi, 8, endpoint=False)
    close = np.full(8, 0.5)
    close[3], close[4], close[5] = 0.09 / math.cos(math.pi / 4), 0.09, 0.09 / math.cos(math.pi / 4)
    pressed = Perception(t=0.0, x=0.0, y=0.0, yaw=0.0, ranges=close, ray_angles=angles8, range_max=0.5)
    assert blocking_body(pressed, Memory(0), P, 0.0) is None
    one = np.full(8, 0.5)
    one[4] = 0.09  # a body touching ahead: one ray sees it
    assert blocking_body(Perception(t=0.0, x=0.0, y=0.0, yaw=0.0, ranges=one, ray_angles=angles8, range_max=0.5),
                         Memory(0), P, 0.0) is not None


def test_the_radial_pull_into_a_dead_body_becomes_a_slide_round_it_then_a_straight_approach():
    layer = PerimeterLayer(P)
    R = ring_radius(RING_TGT, P)
    m = Memory(0, target=RING_TGT, neighbours=ring_pair(R))
    x = R + 0.26  # 0.26 m outside the ring, facing the centre
    free = layer.propose(percept(x=x, yaw=math.pi), m)
    assert free.v > 0 and abs(free.omega) < 1e-6  # straight in
    # a body nobody reports 0.08 m ahead (the diagnosed deadlock): turn to slide round it, not press on
    blocked = layer.propose(percept(x=x, yaw=math.pi, ranges=with_ray(0.0, 0.16), t=0.1), m)
    assert blocked.v == pytest.approx(0.0, abs=1e-9) and abs(blocked.omega) > 0.5
    assert m.detour.sign != 0 and m.detour.slides == 1 and not m.settled
    # facing along the slide (the tangent), the body now beside: it drives along the ring
    tangent = math.copysign(math.pi / 2, m.detour.sign)
    side = layer.propose(percept(x=x, yaw=tangent, ranges=with_ray(-tangent + math.pi, 0.16), t=0.2), m)
    assert side.v > 0
    # just beside it, out of the rays' sight: the body is remembered, the slide goes on
    near = m.detour.wish(percept(x=x, y=0.1 * m.detour.sign, yaw=math.pi, t=0.25), m, P, 0.0, 0.0, 0.26, 0.0, 0.2)
    assert abs(near[0]) < 0.05 and near[1] * m.detour.sign > 0.15  # along the tangent
    # past it: straight toward the ring for detour_hold s, then the ring rule again
    out = m.detour.wish(percept(x=x, y=0.3 * m.detour.sign, yaw=math.pi, t=0.3), m, P, 0.0, 0.0, 0.26, 0.0, 0.2)
    assert out[0] < 0 and abs(out[1]) < 0.1  # toward the centre
    assert m.detour.wish(percept(x=x, t=0.3 + P.detour_hold + 0.1), m, P, 0.0, 0.0, 0.26, 0.0, 0.2) is None


def test_a_heard_robot_in_the_way_is_no_detour_and_a_pinned_robot_on_the_ring_stays():
    layer = PerimeterLayer(P)
    R = ring_radius(RING_TGT, P)
    x = R + 0.26
    m = Memory(0, target=RING_TGT, neighbours=ring_pair(R) + [Neighbour(robot_id=3, x=x - 0.24, y=0.0)])
    layer.propose(percept(x=x, yaw=math.pi, ranges=with_ray(0.0, 0.16)), m)
    assert m.detour.sign == 0  # a live neighbour moves on (protect slows this robot meanwhile)
    # on the ring already (radial error under ring_tolerance), a body beside: no slide
    m = Memory(0, target=RING_TGT, neighbours=ring_pair(R))
    layer.propose(percept(x=R + 0.01, yaw=math.pi / 2, ranges=with_ray(0.0, 0.16)), m)
    assert m.detour.sign == 0


def test_the_approach_to_the_ring_goes_round_a_dead_body_on_its_line():
    c = CongregateLayer(P)
    m = Memory(0, target=RING_TGT)
    free = c.propose(percept(x=2.0, yaw=math.pi), m)
    assert free.v > 0 and abs(free.omega) < 1e-6
    blocked = c.propose(percept(x=2.0, yaw=math.pi, ranges=with_ray(0.0, 0.16)), m)
    assert blocked.v == pytest.approx(0.0, abs=1e-9) and abs(blocked.omega) > 0.5 and m.detour.slides == 1
