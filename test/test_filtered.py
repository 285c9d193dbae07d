"""MovingFilter (content filters): a moved box is a new set of subscriptions; the old set lives `grace` s, then
goes. FanOut (the default): one set of raw subscriptions per process, screened for each member's box."""
from collections.abc import Iterator
from contextlib import contextmanager

import pytest
import rclpy
from collabots_msgs.msg import Chirp, RobotState

from collabots_ros.trust.neighbourhood import FilterBox
from collabots_ros.nodes.filtered import FanOut
from collabots_ros.nodes.screen import Topic
from collabots_ros.nodes.moving_filter import MovingFilter


@contextmanager
def _node(ros_env: dict) -> Iterator:
    """A node in a context of its own, on the test's leased domain (no cross-talk); shut down after."""
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(ros_env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("filtered_test", context=ctx)
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def test_moved_box_resubscribes_and_retires_the_old_set_after_grace(ros_env):
    now = [0.0]
    with _node(ros_env) as node:
        topics = [Topic(RobotState, "/t/a", lambda m: None, 10), Topic(Chirp, "/t/b", lambda m: None, 10)]
        mf = MovingFilter(node, topics, FilterBox(1.5, 0.5), grace=1.0, clock=lambda: now[0])
        base = len(list(node.subscriptions))  # the node's own (e.g. parameter events)
        assert not mf.started
        assert mf.update(1.0, 1.0) and mf.started and len(list(node.subscriptions)) == base + 2
        assert not mf.update(1.3, 1.2)  # still within margin of the centre: nothing changes
        assert len(list(node.subscriptions)) == base + 2 and mf.box.updates == 1
        old = list(mf.current)
        assert mf.update(1.6, 1.0)  # 0.6 m > margin: a new set, the old one still delivering
        assert len(list(node.subscriptions)) == base + 4 and not set(mf.current) & set(old)
        assert mf.box.cx == 1.6 and mf.box.updates == 2
        now[0] = 0.9
        mf.update(1.6, 1.0)
        assert len(list(node.subscriptions)) == base + 4  # inside the grace period
        now[0] = 1.0
        mf.update(1.6, 1.0)
        assert len(list(node.subscriptions)) == base + 2 and all(s not in list(node.subscriptions) for s in old)


def test_fanout_subscribes_once_for_all_its_members_and_never_again(ros_env):
    with _node(ros_env) as node:
        base = len(list(node.subscriptions))
        fan = FanOut()
        a = fan.join(node, [Topic(RobotState, "/t/a", lambda m: None, 10)], FilterBox(1.5, 0.5))
        b = fan.join(node, [Topic(RobotState, "/t/a", lambda m: None, 10)], FilterBox(1.5, 0.5))
        assert len(list(node.subscriptions)) == base and not a.started  # made at the first position
        assert a.update(0.0, 0.0) and a.started and not b.started
        assert len(list(node.subscriptions)) == base + 1 and fan.subscriptions[0].qos_profile.depth == 20  # 2 x 10
        assert b.update(1.0, 0.0)
        assert not a.update(0.3, 0.0) and a.update(5.0, 5.0) and a.box.updates == 2  # the box follows
        assert len(list(node.subscriptions)) == base + 1
        with pytest.raises(ValueError):
            fan.join(node, [Topic(RobotState, "/t/other", lambda m: None, 10)], FilterBox(1.5, 0.5))


def test_resized_box_resubscribes_at_the_next_position_without_moving(ros_env):
    with _node(ros_env) as node:
        box = FilterBox(1.5, 0.5)
        mf = MovingFilter(node, [Topic(RobotState, "/t/a", lambda m: None, 10)], box, grace=1.0)
        assert mf.update(1.0, 1.0) and not mf.update(1.0, 1.0)
        old = list(mf.current)
        box.resize(3.0, 0.5)  # comm_range set at run time
        assert mf.update(1.0, 1.0) and not set(mf.current) & set(old)
        assert box.parameters() == ["-2.500000", "4.500000", "-2.500000", "4.500000"] and box.updates == 2


def test_sender_position_reads_x_y_of_every_swarm_message_from_its_bytes():
    from collabots_msgs.msg import PheromoneDeposit
    from rclpy.serialization import serialize_message

    from collabots_ros.nodes.screen import sender_position
    for frame_id in ("", "w", "world", "abc", "x" * 64):  # every padding the frame_id's length can leave
        for msg in (RobotState(robot_id=3, x=1.25, y=-7.5), Chirp(sender_id=3, x=1.25, y=-7.5, seq=9),
                    PheromoneDeposit(sender_id=3, x=1.25, y=-7.5, deposit_id="3:1", amounts=[0.5], edge_from=[0],
                                     edge_to=[1])):
            msg.header.frame_id = frame_id
            assert sender_position(serialize_message(msg)) == (1.25, -7.5), (type(msg).__name__, frame_id)


def test_sender_reads_the_id_too_and_a_member_skips_its_own_echo_unread(ros_env, monkeypatch):
    import collabots_ros.nodes.screen as filtered
    from rclpy.serialization import serialize_message
    assert filtered.sender(serialize_message(Chirp(sender_id=77, x=0.5, y=2.0))) == (77, 0.5, 2.0)
    built, got, outside = [], [], []
    real = filtered.deserialize_message
    monkeypatch.setattr(filtered, "deserialize_message", lambda d, t: built.append(1) or real(d, t))
    with _node(ros_env) as node:
        fan = FanOut()
        m = fan.join(node, [Topic(RobotState, "/t/a", got.append, 10)], FilterBox(1.0, 0.5),
                     on_outside=lambda: outside.append(1), own_id=4)
        m.update(0.0, 0.0)
        take = fan.subscriptions[0].callback
        take(serialize_message(RobotState(robot_id=4, x=0.0, y=0.0)))  # its own: neither read nor counted
        assert built == [] and got == [] and outside == []
        take(serialize_message(RobotState(robot_id=5, x=float("nan"), y=0.0)))  # the node's checks decide
        assert len(built) == 1 and len(got) == 1


def test_sender_position_refuses_what_is_not_plain_cdr_of_that_shape():
    from collabots_ros.nodes.screen import sender_position
    assert sender_position(b"") is None
    assert sender_position(b"\x00\x07" + bytes(40)) is None  # XCDR2: not read here, deserialised instead
    assert sender_position(b"\x00\x01\x00\x00" + bytes(8) + (1000).to_bytes(4, "little") + bytes(40)) is None
    assert sender_position(b"\x00\x01\x00\x00" + bytes(8) + (6).to_bytes(4, "little") + bytes(10)) is None  # cut


def test_samples_from_outside_the_box_are_dropped_before_deserialisation(ros_env):
    from rclpy.serialization import serialize_message
    got, outside = [], []
    with _node(ros_env) as node:
        fan = FanOut()
        m = fan.join(node, [Topic(RobotState, "/t/a", got.append, 10)], FilterBox(1.0, 0.5),
                     on_outside=lambda: outside.append(1))
        other = fan.join(node, [Topic(RobotState, "/t/a", got.append, 10)], FilterBox(1.0, 0.5))
        m.update(0.0, 0.0)
        take = fan.subscriptions[0].callback
        del other  # a member without a position hears nothing
        take(serialize_message(RobotState(robot_id=1, x=0.9, y=0.0)))  # within comm_range 1.0
        take(serialize_message(RobotState(robot_id=2, x=1.4, y=0.0)))  # in the 1.5 m half-box, beyond range
        take(serialize_message(RobotState(robot_id=3, x=1.6, y=0.0)))  # outside the box: dropped, counted
        assert [m.robot_id for m in got] == [1] and len(outside) == 2
        assert m.update(2.0, 0.0) and m.box.cx == 2.0  # the box follows; no new subscription
        take(serialize_message(RobotState(robot_id=2, x=1.6, y=0.0)))
        assert [m.robot_id for m in got] == [1, 2] and fan.taken == 4


def test_each_member_of_a_fanout_hears_what_its_own_box_holds_from_one_deserialisation(ros_env, monkeypatch):
    import collabots_ros.nodes.screen as filtered
    from rclpy.serialization import serialize_message
    built = []
    real = filtered.deserialize_message
    monkeypatch.setattr(filtered, "deserialize_message", lambda d, t: built.append(1) or real(d, t))
    with _node(ros_env) as node:
        fan = FanOut()
        heard = {k: [] for k in "abc"}
        out = {k: 0 for k in "abc"}

        def join(k, x):
            def outside():
                out[k] += 1
            m = fan.join(node, [Topic(RobotState, "/t/a", heard[k].append, 10)], FilterBox(1.0, 0.5),
                         on_outside=outside)
            m.update(x, 0.0)
        join("a", 0.0), join("b", 1.0), join("c", 10.0)
        take = fan.subscriptions[0].callback
        for i, x in enumerate([-1.0, 0.5, 2.0, 10.0]):
            built.clear()
            take(serialize_message(RobotState(robot_id=i, x=x, y=0.0)))
            assert len(built) == 1  # once, whichever members hold it
        assert {k: [m.robot_id for m in v] for k, v in heard.items()} == {"a": [0, 1], "b": [1, 2], "c": [3]}
        assert out == {"a": 2, "b": 2, "c": 3}
        built.clear()
        take(serialize_message(RobotState(robot_id=9, x=50.0, y=0.0)))  # nobody's: never deserialised
        assert built == [] and out == {"a": 3, "b": 3, "c": 4}


def test_screening_many_samples_at_once_does_what_screening_each_does():
    """screen_all (lockstep's delivery: the range check over every member at once) against screen, sample by
    sample, on the same members and samples: the same deliveries in the same order, the same rejections and
    the same outside counts. Samples from members, from strangers near and far, with NaN positions, oversized,
    malformed and unreadable (too short to hold a sender)."""
    import math
    import random

    from rclpy.serialization import serialize_message

    from collabots_ros.nodes.screen import MAX_SAMPLE_BYTES, Member, screen, screen_all

    rng = random.Random(7)

    def members(log: list) -> list[Member]:
        out = []
        for i in range(12):
            counts = {"outside": 0}
            m = Member(FilterBox(1.5, 0.5), {"/swarm/pose": lambda msg, i=i: log.append((i, msg.robot_id, repr(msg.x)))},
                       on_reject=lambda why, i=i: log.append((i, "reject", why)),
                       on_outside=lambda n=1, c=counts: c.__setitem__("outside", c["outside"] + n), own_id=i)
            m.update(rng.uniform(0, 6), rng.uniform(0, 6)) if i != 5 else m.update(math.nan, 1.0)
            m.counts = counts
            out.append(m)
        return out

    samples = []
    for k in range(300):
        rid = rng.choice([*range(12), 40, 41, 4_000_000_000])
        x, y = rng.uniform(-1, 7), rng.uniform(-1, 7)
        if k % 37 == 0:
            x = math.nan
        data = serialize_message(RobotState(robot_id=rid, x=x, y=y))
        if k % 53 == 0:
            data = data[:30] + b"\xff" * 8  # a sender, then garbage: malformed
        if k % 61 == 0:
            data = data[:6]  # no sender to read: deserialised (and refused) for every member
        if k % 71 == 0:
            data = data + b"\0" * MAX_SAMPLE_BYTES
        samples.append((data, RobotState, "/swarm/pose"))

    state = rng.getstate()
    one_log: list = []
    each = members(one_log)
    for data, t, name in samples:
        screen(data, t, name, each)
    rng.setstate(state)
    all_log: list = []
    together = members(all_log)
    screen_all(samples, together)
    assert all_log == one_log and len(one_log) > 100
    assert [m.counts["outside"] for m in together] == [m.counts["outside"] for m in each]
    assert sum(m.counts["outside"] for m in each) > 100
    assert any(e[1] == "reject" and e[2] == "malformed sample" for e in one_log)
    assert any(e[1] == "reject" and e[2] == "oversized sample" for e in one_log)
