"""Polled inputs (poll_inputs, the default): the executor never waits on the swarm and the tick-read sensor
subscriptions; the node takes what queued at its tick, through the same callbacks."""
import time

import rclpy
from collabots_msgs.msg import RobotState
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import qos_profile_sensor_data
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import Illuminance

from collabots_ros.trust.neighbourhood import FilterBox
from collabots_ros.nodes.filtered import FanOut
from collabots_ros.nodes.screen import Topic
from collabots_ros.nodes.polled import Latest, Polled, SampleWait, polled_subscription, take_raw
from ros_probe import robot_node


def _context(ros_env):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(ros_env["ROS_DOMAIN_ID"]))  # a leased domain: no cross-talk
    return ctx


def _until(pred, timeout=5.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.05)
    return pred()


def test_a_polled_fanout_is_never_run_by_the_executor_and_poll_hands_out_what_queued(ros_env):
    ctx = _context(ros_env)
    node = rclpy.create_node("polled_test", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    got, outside = [], []
    try:
        fan = FanOut()
        m = fan.join(node, [Topic(RobotState, "/t/pose", got.append, 10)], FilterBox(1.0, 0.5),
                     on_outside=lambda: outside.append(1), poll=True)
        m.update(0.0, 0.0)
        assert not any(executor.can_execute(s) for s in fan.subscriptions)
        pub = node.create_publisher(RobotState, "/t/pose", 10)
        assert _until(lambda: pub.get_subscription_count() == 1)
        for i, x in enumerate([0.5, 5.0, 1.0]):
            pub.publish(RobotState(robot_id=i, x=x, y=0.0))
        executor.spin_once(timeout_sec=0.3)  # a polled subscription's callback raises if the executor runs it
        taken = []
        assert _until(lambda: taken.append(m.poll()) or sum(taken) == 3)
        assert [s.robot_id for s in got] == [0, 2] and len(outside) == 1
        assert m.poll() == 0 and fan.taken == 3
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def test_members_of_a_fanout_all_poll_or_none_does(ros_env):
    ctx = _context(ros_env)
    node = rclpy.create_node("polled_mix", context=ctx)
    try:
        fan = FanOut()
        fan.join(node, [Topic(RobotState, "/t/pose", print, 10)], FilterBox(1.0, 0.5), poll=True)
        try:
            fan.join(node, [Topic(RobotState, "/t/pose", print, 10)], FilterBox(1.0, 0.5), poll=False)
        except ValueError as e:
            assert "polls" in str(e)
        else:
            raise AssertionError("a FanOut took a member that does not poll beside one that does")
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def test_latest_hands_on_the_newest_reading_and_counts_a_malformed_one(ros_env):
    ctx = _context(ros_env)
    node = rclpy.create_node("polled_latest", context=ctx)
    seen, rejected = [], []
    try:
        sub = polled_subscription(node, Polled(), Illuminance, "/t/light", qos_profile_sensor_data)
        light = Latest(sub, Illuminance, lambda m: seen.append(m.illuminance), rejected.append)
        pub = node.create_publisher(Illuminance, "/t/light", qos_profile_sensor_data)
        assert _until(lambda: pub.get_subscription_count() == 1)
        assert light.poll() is False and seen == []
        for v in (1.0, 2.0, 3.0):
            pub.publish(Illuminance(illuminance=v))
        assert _until(lambda: light.poll())
        assert _until(lambda: (light.poll() or True) and seen and seen[-1] == 3.0)
        assert len(seen) <= 3 and 1.0 not in seen[-1:]
        pub.publish(b"\x00\x01\x00\x00\xff")  # serialized bytes that are no Illuminance
        assert _until(lambda: light.poll() or bool(rejected))
        assert rejected == ["malformed sensor sample"]
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def _waited_subscriptions(ros_env, *params: str) -> int:
    with robot_node(ros_env, "lockstep:=false", *params) as node:  # the five sensor topics are free-running's
        executor = SingleThreadedExecutor(context=node.context)
        try:
            return sum(1 for s in node.subscriptions if executor.can_execute(s))
        finally:
            executor.shutdown()


def test_a_polling_robot_node_leaves_its_five_sensors_out_of_the_wait_set(ros_env):
    polling = _waited_subscriptions(ros_env)
    waking = _waited_subscriptions(ros_env, "poll_inputs:=false")
    assert waking - polling == 5, (polling, waking)  # odometry, cliff, proximity, light, ground


def test_the_wall_tick_makes_the_timers_anew_when_sim_time_runs_on_without_a_control_tick(ros_env):
    with robot_node(ros_env, "lockstep:=false") as node:  # sim-time timers are free-running's
        assert node.timers_made == 1 and node.state_in_tick  # state_rate 5 Hz <= control_rate 10 Hz
        sim = [0.0]
        node._now = lambda: sim[0]
        node._wall_tick()  # sim time at 0: the sensors are read, nothing is judged
        sim[0] = 1.5
        node._wall_tick(), node._wall_tick()
        assert node.timers_made == 1  # 1.5 s without a tick: late, not dead
        sim[0] = 5.0
        node.last_tick = 4.9
        node._wall_tick(), node._wall_tick()
        assert node.timers_made == 1  # ticking
        sim[0] = 8.0
        node._wall_tick()
        assert node.timers_made == 1  # one wall tick that sees a stall may be a starved process
        node._wall_tick()
        assert node.timers_made == 2 and node.timers_made_at == 8.0
        node._wall_tick()
        assert node.timers_made == 2  # counted from the new timers


def test_a_polled_moving_filter_takes_from_its_current_and_retiring_sets(ros_env):
    from collabots_ros.nodes.moving_filter import MovingFilter
    ctx = _context(ros_env)
    node = rclpy.create_node("polled_filter", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    got, now = [], [0.0]
    try:
        mf = MovingFilter(node, [Topic(RobotState, "/t/cf", got.append, 10)], FilterBox(1.0, 0.5), grace=5.0,
                          clock=lambda: now[0], poll=True)
        mf.update(0.0, 0.0)
        mf.update(1.0, 0.0)  # moved: a new set, the old one retiring for 5 s
        assert len(mf.current) == 1 and len(mf.retiring) == 1
        assert not any(executor.can_execute(s) for s in node.subscriptions if s in mf.current)
        pub = node.create_publisher(RobotState, "/t/cf", 10)
        assert _until(lambda: pub.get_subscription_count() == 2)
        pub.publish(RobotState(robot_id=1, x=0.5, y=0.0))  # in both boxes: taken from both sets
        executor.spin_once(timeout_sec=0.3)
        taken = []
        assert _until(lambda: taken.append(mf.poll()) or sum(taken) >= 2)
        assert [m.robot_id for m in got] == [1, 1]  # the node de-duplicates (pose is latest-wins)
        now[0] = 6.0
        assert mf.poll() == 0 and mf.retiring == []  # the retired set goes at the next poll
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def test_a_sample_wait_sleeps_until_a_polled_subscription_holds_a_sample_or_the_timeout(ros_env):
    ctx = _context(ros_env)
    node = rclpy.create_node("sample_wait_test", context=ctx)
    try:
        sub = polled_subscription(node, Polled(), RobotState, "/t/wait", 10)
        waiter = SampleWait(node, [sub])
        t0 = time.monotonic()
        waiter.wait(0.3)  # nothing sent: the whole timeout
        assert time.monotonic() - t0 >= 0.25 and take_raw(sub, RobotState) is None
        pub = node.create_publisher(RobotState, "/t/wait", 10)
        assert _until(lambda: pub.get_subscription_count() == 1)
        pub.publish(RobotState(robot_id=7))
        t0 = time.monotonic()
        waiter.wait(5.0)  # woken by the sample, long before the timeout
        assert time.monotonic() - t0 < 2.0
        data = take_raw(sub, RobotState)
        assert data is not None and deserialize_message(data, RobotState).robot_id == 7
        waiter.destroy()
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
