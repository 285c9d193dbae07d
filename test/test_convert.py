"""Messages <-> core (collabots_ros.nodes.convert), without DDS: every field the nodes read or write."""
import math

import numpy as np
import pytest
from collabots_msgs.msg import Chirp, PheromoneDeposit, RobotState
from msg_samples import samples
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Illuminance, LaserScan, Range

from collabots_ros.behaviour.controller import BehaviourParams, Controller
from collabots_ros.behaviour.perception import (
    Action,
    Advertised,
    ChirpHeard,
    ChirpKind,
    ChirpOut,
    Layer,
    Neighbour,
)
from collabots_ros.core.pheromone import PheromoneTable
from collabots_ros.trust.neighbourhood import Limits, Neighbourhood
from collabots_ros.nodes import convert
from collabots_ros.trust import signing
from collabots_ros.trust import plausibility
from collabots_ros.nodes import world_convert


def _odom(x=1.0, y=2.0, yaw=0.7, vx=0.1, vy=-0.2, wz=0.3, sec=4) -> Odometry:
    return convert.odometry(3, convert.to_time(sec + 0.25), x, y, yaw, vx, vy, wz)


def test_time_and_yaw_round_trip():
    t = convert.to_time(12.9999999999)  # rounds up to the next second, not back to 12.0
    assert (t.sec, t.nanosec) == (13, 0)
    t = convert.to_time(3.25)
    assert (t.sec, t.nanosec) == (3, 250_000_000)
    for yaw in (-3.0, -0.5, 0.0, 1.2, 3.1):
        o = _odom(yaw=yaw)
        assert convert.quat_to_yaw(o.pose.pose.orientation) == pytest.approx(yaw, abs=1e-12)


def test_world_odometry_is_what_the_robot_perceives():
    o = _odom()
    assert (o.header.frame_id, o.child_frame_id) == ("world", "robot_3/base_link")
    assert convert.odom_xy(o) == (1.0, 2.0)
    scan = world_convert.proximity_scan(3, o.header.stamp, np.linspace(-math.pi, math.pi, 8, endpoint=False),
                                  np.array([0.1, 0.2, np.inf, 0.4, 0.5, 0.6, 0.7, 0.8]), 0.08, 0.582)
    p = convert.perception(5.0, o, scan, light=0.4, on_target=True, cliff=0.0, neighbours={}, chirps=[])
    assert (p.t, p.x, p.y, p.vx, p.vy, p.omega) == (5.0, 1.0, 2.0, 0.1, -0.2, 0.3)
    assert p.yaw == pytest.approx(0.7) and p.light == 0.4 and p.on_target and p.range_max == 0.582
    assert p.ranges[2] == 0.582  # a ray that hit nothing reads as range_max
    assert p.ray_angles[1] - p.ray_angles[0] == pytest.approx(2 * math.pi / 8)
    none = convert.perception(5.0, o, None, 0.0, False, math.nan, {}, [])
    assert none.ranges.size == 0 and none.range_max == 1.0


def test_sensor_readings_reject_what_is_not_a_reading():
    assert convert.light_reading(Illuminance(illuminance=float("nan"))) == 0.0
    assert convert.light_reading(world_convert.illuminance(1, convert.to_time(0.0), 0.6)) == 0.6
    c = world_convert.cliff_range(1, convert.to_time(0.0), 0.03, 0.05)
    assert (c.radiation_type, c.max_range, convert.cliff_reading(c)) == (Range.INFRARED, 0.05, pytest.approx(0.03))
    assert math.isnan(convert.cliff_reading(Range(range=-1.0)))
    assert math.isnan(convert.cliff_reading(Range(range=float("inf"))))


def test_robot_state_carries_the_target_radius():
    """RobotState.target_radius was always 0: it now carries the controller's target estimate."""
    c = Controller(3, BehaviourParams(), np.random.default_rng(0))
    o = _odom(x=0.0, y=0.0, yaw=0.0)
    call = ChirpHeard(sender=9, origin=9, kind=int(ChirpKind.COME_HITHER), x=0.0, y=0.0, target_x=3.0,
                      target_y=0.0, target_radius=0.3, strength=1.0, hops=0, seq=1, stamp=0.0)
    scan = world_convert.proximity_scan(3, o.header.stamp, np.linspace(-math.pi, math.pi, 8, endpoint=False),
                                  np.full(8, 1.0), 0.08, 1.0)
    c.step(convert.perception(0.0, o, scan, 0.0, False, math.nan, {}, []))
    caller = {9: Neighbour(9, 0.0, 0.0, stamp=0.1, target_x=3.0, target_y=0.0)}  # heard, backing its call
    a = c.step(convert.perception(0.1, o, scan, 0.0, False, math.nan, caller, [call]))
    m = deserialize_message(serialize_message(convert.robot_state(3, o, 0.0, a, False)), RobotState)
    assert m.target_known and (m.target_x, m.target_y, m.target_radius) == (3.0, 0.0, pytest.approx(0.3))
    assert m.layer == Layer.CONGREGATE
    # no estimate: the fields say so (0, not a stale or NaN radius)
    idle = convert.robot_state(3, o, 0.0, None, True)
    assert not idle.target_known and idle.target_radius == 0.0 and idle.on_target
    assert idle.layer == RobotState.LAYER_WANDER and math.isnan(idle.best_fitness)


def test_robot_state_round_trips_into_the_neighbour_a_receiver_sees():
    a = Action(v=0.1, omega=0.0, layer=int(Layer.PERIMETER),
               state=Advertised(on_target=True, fitness=0.9, best_x=3.0, best_y=4.0, perimeter_angle=1.1,
                                target_x=5.0, target_y=6.0, target_radius=0.5, links=(1, 7), heading_vote=0.3))
    m = convert.robot_state(4, _odom(), 0.42, a, False)
    assert m.header.stamp == _odom().header.stamp and m.fitness == 0.42
    assert plausibility.state_reject_reason(m, Limits()) is None
    n = convert.neighbour_from_state(m, 9.0, max_robot_id=1023)
    assert (n.robot_id, n.x, n.y, n.vx, n.vy, n.stamp) == (4, 1.0, 2.0, 0.1, -0.2, 9.0)
    assert (n.fitness, n.best_x, n.best_y, n.on_target, n.layer) == (0.9, 3.0, 4.0, True, Layer.PERIMETER)
    assert (n.target_x, n.target_y, n.perimeter_angle, n.links, n.heading_vote) == (5.0, 6.0, 1.1, (1, 7), 0.3)


def test_neighbour_from_an_odd_state_drops_what_it_cannot_trust():
    m = samples()["RobotState"]
    m.links = [3, 1, 5000, 2] + list(range(20, 40))  # itself, an unknown id, and too many
    m.target_known, m.target_x = True, float("nan")
    m.perimeter_angle = m.heading_vote = float("inf")
    n = convert.neighbour_from_state(m, 0.0, max_robot_id=1023)
    assert n.links == (1, 2) + tuple(range(20, 32))  # of the first 16 ids, those that name another robot
    assert math.isnan(n.target_x) and math.isnan(n.target_y)
    assert math.isnan(n.perimeter_angle) and math.isnan(n.heading_vote)
    m.fitness = float("nan")
    assert plausibility.state_reject_reason(m, Limits()) == "non-finite value"


def test_chirp_round_trip_and_clamps():
    out = ChirpOut(origin=2, seq=8, kind=int(ChirpKind.ASSEMBLE), target_x=6.0, target_y=7.0,
                   target_radius=0.5, strength=1.7, hops=300)
    m = convert.chirp_msg(5, 0.5, 0.75, out, convert.to_time(13.0))
    assert (m.strength, m.hops, m.header.frame_id) == (1.0, 255, "world")  # clamped to what the message holds
    m = deserialize_message(serialize_message(m), Chirp)
    assert plausibility.chirp_reject_reason(m, Limits()) is None
    h = convert.chirp_heard(m, 13.5)
    assert (h.sender, h.origin, h.kind, h.x, h.y, h.seq, h.stamp) == (5, 2, Chirp.ASSEMBLE, 0.5, 0.75, 8, 13.5)
    assert (h.target_x, h.target_y, h.target_radius, h.strength, h.hops) == (6.0, 7.0, 0.5, 1.0, 255)
    assert convert.chirp_key(m) == (5, 2, 8, Chirp.ASSEMBLE)


def test_deposit_round_trip_merges_exactly_once():
    mine, theirs = PheromoneTable(owner="4"), PheromoneTable(owner="9")
    dep = mine.deposit([0, 5, 9], hops=2)
    m = deserialize_message(serialize_message(convert.deposit_msg(4, 2.0, 3.0, dep, [0, 5, 9], convert.to_time(1.0))),
                            PheromoneDeposit)
    assert (m.deposit_id, m.seq, list(m.path), m.hops) == (dep.deposit_id, int(dep.deposit_id.split(":")[1]), [0, 5, 9], 2)
    assert plausibility.deposit_reject_reason(m, n_places=10, lim=Limits()) is None
    assert plausibility.deposit_reject_reason(m, n_places=6, lim=Limits()) == "unknown place"
    got = convert.deposit_from_msg(m)
    assert (got.deposit_id, got.sender, got.edges, got.hops) == (dep.deposit_id, "4", list(dep.edges), 2.0)
    assert theirs.merge(got) and not theirs.merge(got)
    assert theirs.as_dict() == pytest.approx(mine.as_dict())


def test_status_and_world_messages():
    h = Neighbourhood(6, 1.0)
    assert h.in_range(2, 0.5, 0.0, 0.0, 0.0, now=1.0) and not h.in_range(3, 5.0, 0.0, 0.0, 0.0, now=1.0)
    s = convert.robot_status(6, h, 7, now=1.5, stamp=convert.to_time(1.5))
    assert (s.delivered, s.out_of_range, s.filter_updates, s.neighbours, list(s.heard)) == (1, 1, 7, 1, [2])
    gt = np.array([[0, 0, 0, 0, 0], [1.0, 2.0, 0.5, 0.1, 0.2], [3.0, 4.0, -0.5, 0.0, 0.0]])
    t = world_convert.ground_truth(convert.to_time(2.0), [1, 2], gt)
    assert (list(t.robot_ids), list(t.x), list(t.yaw), list(t.vy)) == ([1, 2], [1.0, 3.0], [0.5, -0.5], [0.2, 0.0])
    w = world_convert.world_status(15.5, 7.0, 2.2, 1.0, 12, 11, [(1, 2), (2, 5)])
    assert (w.header.stamp.sec, w.target_real_time_factor, list(w.links_a), list(w.links_b)) == (15, 1.0, [1, 2], [2, 5])
    scan = world_convert.proximity_scan(0, convert.to_time(0.0), np.array([0.5]), np.array([0.3]), 0.08, 0.6)
    assert isinstance(scan, LaserScan) and scan.angle_increment == 0.0 and list(scan.ranges) == [pytest.approx(0.3)]


# --- the swarm key ------------------------------------------------------------------------------
from collabots_ros.trust.swarm_key import Freshness, SwarmKey

KEY = SwarmKey(b"a swarm key of the test, 32 byte")


def _swarm_samples():
    s = samples()
    out = {}
    for name in ("RobotState", "Chirp", "PheromoneDeposit"):
        m = s[name]
        m.mac = []
        out[name] = m
    return out


@pytest.mark.parametrize("name", ["RobotState", "Chirp", "PheromoneDeposit"])
def test_signed_message_verifies_after_cdr_and_any_changed_field_does_not(name):
    m = signing.sign(KEY, _swarm_samples()[name])
    assert len(m.mac) == 32
    now = signing.stamp_seconds(m)
    wire = serialize_message(m)
    got = deserialize_message(wire, type(m))
    assert signing.auth_reject_reason(KEY, Freshness(), got, now) is None
    assert signing.auth_reject_reason(None, Freshness(), got, now) is None  # no key: macs ignored
    assert signing.auth_reject_reason(SwarmKey(b"another key, also 32 bytes long!"), Freshness(), got, now) == "bad MAC"
    # every field but the mac is covered: change each one, the tag no longer verifies
    for field, kind in m.get_fields_and_field_types().items():
        if field == "mac":
            continue
        forged = deserialize_message(wire, type(m))
        _perturb(forged, field, kind)
        assert signing.auth_reject_reason(KEY, Freshness(), forged, now) == "bad MAC", field
    unsigned = deserialize_message(wire, type(m))
    unsigned.mac = []
    assert signing.auth_reject_reason(KEY, Freshness(), unsigned, now) == "unsigned message"


def _perturb(m, field: str, kind: str) -> None:
    v = getattr(m, field)
    if kind.startswith("collabots_msgs/Header"):
        m.header.stamp.nanosec += 1
    elif kind.startswith("geometry_msgs/Pose"):
        m.pose.orientation.w += 0.5
    elif kind.startswith("geometry_msgs/Twist"):
        m.velocity.angular.z += 0.5
    elif kind.startswith("geometry_msgs/Point"):
        m.target.y += 0.5
    elif kind == "boolean":
        setattr(m, field, not v)
    elif kind.startswith("string"):
        setattr(m, field, v + "x")
    elif kind.startswith("sequence<double"):
        setattr(m, field, [*v, 0.5])
    elif kind.startswith("sequence"):
        setattr(m, field, [*v, 1])
    elif kind == "double":
        setattr(m, field, v + 0.5)
    else:
        setattr(m, field, v + 1)


def test_header_frame_id_is_signed_too():
    m = signing.sign(KEY, _swarm_samples()["Chirp"])
    m.header.frame_id = "robot_1/base_link"
    assert signing.auth_reject_reason(KEY, Freshness(), m, signing.stamp_seconds(m)) == "bad MAC"


def test_a_tag_of_one_kind_does_not_pass_for_another():
    s = _swarm_samples()
    st = signing.sign(KEY, s["RobotState"])
    ch = s["Chirp"]
    ch.mac = st.mac
    assert signing.auth_reject_reason(KEY, Freshness(), ch, signing.stamp_seconds(ch)) == "bad MAC"


def test_replays_of_signed_messages():
    fresh = Freshness(window=2.0)
    st = signing.sign(KEY, _swarm_samples()["RobotState"])
    t = signing.stamp_seconds(st)
    assert signing.auth_reject_reason(KEY, fresh, st, t + 0.1) is None
    assert signing.auth_reject_reason(KEY, fresh, st, t + 0.2) == ""  # the same copy again: dropped quietly
    assert signing.auth_reject_reason(KEY, fresh, st, t + 30.0) == "stamp outside the replay window"
    older = _swarm_samples()["RobotState"]
    older.header.stamp.sec -= 1
    signing.sign(KEY, older)
    assert signing.auth_reject_reason(KEY, fresh, older, t + 0.3) == "replayed or reordered RobotState"
    ch = signing.sign(KEY, _swarm_samples()["Chirp"])
    assert signing.auth_reject_reason(KEY, fresh, ch, signing.stamp_seconds(ch) + 2.5) == "stamp outside the replay window"


def test_a_late_replay_is_refused_by_a_receiver_that_never_took_the_original():
    """A chirp or deposit recorded at t and replayed later, inside the window, to a receiver that was out of
    range at t: refused once the receiver has taken a RobotState of its sender newer than t + sender_lag."""
    for name in ("Chirp", "PheromoneDeposit"):
        fresh = Freshness(window=5.0, sender_lag=1.0)
        old = signing.sign(KEY, _swarm_samples()[name])
        t = signing.stamp_seconds(old)
        assert signing.auth_reject_reason(KEY, fresh, old, t + 0.1) is None  # fresh, nothing known of its sender
        st = _swarm_samples()["RobotState"]
        st.robot_id = old.sender_id
        st.header.stamp = convert.to_time(t + 1.5)
        signing.sign(KEY, st)
        assert signing.auth_reject_reason(KEY, fresh, st, t + 1.6) is None  # the sender heard since
        assert signing.auth_reject_reason(KEY, fresh, old, t + 2.0) == "stale for its sender", name
        recent = _swarm_samples()[name]
        recent.header.stamp = convert.to_time(t + 1.2)  # within sender_lag of that state: a genuine late one
        signing.sign(KEY, recent)
        assert signing.auth_reject_reason(KEY, fresh, recent, t + 2.0) is None, name


def test_sign_without_a_key_leaves_the_message_unsigned():
    m = signing.sign(None, _swarm_samples()["Chirp"])
    assert len(m.mac) == 0


def _lockstep_samples():
    from collabots_msgs.msg import Step, StepCommand, StepCommands
    step = Step(period=12, announce=False, stop=False, observe=True, robot_processes=3, listeners=1,
                robot_ids=[0, 1, 2], counted_ids=[0, 1, 2, 3], states_sent=[4, 4, 4, 2], chirps_sent=[0, 1, 0, 0],
                deposits_sent=[0, 0, 1, 0], hello_ids=[0, 1], ready_ids=[0])
    step.header.stamp, step.header.frame_id = convert.to_time(1.2), "world"
    cmd = StepCommand(robot_id=2, period=12, phase=StepCommand.COMMAND, process_id=77, v=0.1, omega=-0.3,
                      states_sent=5, chirps_sent=1, deposits_sent=0, link_other=[3], link_attach=[True],
                      link_hinge=[False], remove_ids=[4], stop=False)
    batch = StepCommands(period=12, process_id=77, robot_ids=[2, 5], v=[0.1, 0.2], omega=[-0.3, 0.0],
                         states_sent=[5, 4], chirps_sent=[1, 0], deposits_sent=[0, 2], link_count=[1, 0],
                         link_other=[3], link_attach=[True], link_hinge=[False])
    return {"Step": step, "StepCommand": cmd, "StepCommands": batch}


@pytest.mark.parametrize("name", ["Step", "StepCommand", "StepCommands"])
def test_lockstep_messages_signed_over_every_field(name):
    m = signing.sign(KEY, _lockstep_samples()[name])
    wire = serialize_message(m)
    assert signing.lockstep_reject_reason(KEY, deserialize_message(wire, type(m))) is None
    assert signing.lockstep_reject_reason(None, deserialize_message(wire, type(m))) is None
    for field, kind in m.get_fields_and_field_types().items():
        if field == "mac":
            continue
        forged = deserialize_message(wire, type(m))
        if kind.startswith("sequence<boolean, "):
            setattr(forged, field, [*getattr(forged, field), True])
        else:
            _perturb(forged, field, kind)
        assert signing.lockstep_reject_reason(KEY, forged) == "bad MAC", field
    unsigned = deserialize_message(wire, type(m))
    unsigned.mac = []
    assert signing.lockstep_reject_reason(KEY, unsigned) == "unsigned message"
