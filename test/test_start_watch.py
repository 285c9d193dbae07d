"""Lockstep start-up across hosts (docs/deployment.md): a robot host's launcher follows the world's announces (its
start-up watch restarts a process that holds the start-up, as on one host), and a robot process makes anew a
reader that DDS matched on its own side only (no frame while announces come, no announce from a matched Step
writer). Real rclpy nodes in the test process, on the test's domain."""
import time

import rclpy
from collabots_msgs.msg import Step, StepCommand
from ros_probe import probe_node, robot_node

from collabots_ros.lockstep import ANNOUNCE, OBSERVER
from collabots_ros.nodes.lockstep import COMMAND_TOPIC, RENEW_ANNOUNCES, RENEW_SILENT_CHECKS, STEP_QOS, STEP_TOPIC
from collabots_ros.nodes.measure import MeasureNode, Topology


def test_a_robot_hosts_measurement_follows_the_announces_and_can_send_leave(ros_env):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(ros_env["ROS_DOMAIN_ID"]))
    try:
        plain = MeasureNode(Topology(0.0, 0.0, 1.0, 0.1, 0.5, v_max=0.2), 0.8, context=ctx,
                            start_parameter_services=False)
        node = MeasureNode(Topology(0.0, 0.0, 1.0, 0.1, 0.5, v_max=0.2), 0.8, watch_steps=True, context=ctx,
                           start_parameter_services=False)
        steps = lambda n: [s for s in n.subscriptions if s.topic_name == STEP_TOPIC]  # noqa: E731
        assert not steps(plain) and len(steps(node)) == 1
        assert [p.topic_name for p in node.publishers if p.topic_name == COMMAND_TOPIC] == [COMMAND_TOPIC]
        node._on_step(Step(period=ANNOUNCE, announce=True, robot_ids=[0, 1, 2], hello_ids=[0, 1],
                                   ready_ids=[0]))
        hello, ready, ids, since = node.start_seen
        assert (hello, ready, ids) == ({0, 1}, {0}, (0, 1, 2)) and since <= time.monotonic()
        node._on_step(Step(period=ANNOUNCE, announce=True, robot_ids=[0, 1, 2], hello_ids=[0, 1],
                                   ready_ids=[0]))
        assert node.start_seen[3] == since  # no change: the stall is counted from the first
        node._on_step(Step(period=7, robot_ids=[0, 1, 2]))
        assert node.step_period == 7
        with probe_node(ros_env, "leave_probe") as probe:
            got: list[StepCommand] = []
            probe.create_subscription(StepCommand, COMMAND_TOPIC, got.append, 10)
            assert probe.spin_until(lambda: node.answer.get_subscription_count() >= 1, 10.0)
            node.leave([4, 5])
            assert probe.spin_until(lambda: got, 10.0)
            assert got[0].robot_id == OBSERVER and got[0].phase == StepCommand.LEAVE and list(got[0].remove_ids) == [4, 5]
        plain.destroy_node()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_a_reader_matched_on_one_side_only_is_made_anew(ros_env):
    with robot_node(ros_env) as n:
        d = n.driver
        frames = n.frames.sub
        d.announces = 1  # announces come, and still no frame: after RENEW_ANNOUNCES of them, a new frame reader
        d.renew_stalled()
        assert n.frames.sub is frames and d.renewed == 0
        d.announces = 1 + RENEW_ANNOUNCES
        d.renew_stalled()
        assert n.frames.sub is not frames and d.renewed == 1
        assert [s.topic_name for s in n.subscriptions].count("/robot_0/sensors") == 1  # the old one is gone

        d.announces, step = 0, d.step_sub  # no announce while the world's Step writer is matched
        d.renew_stalled()
        assert d.silent_checks == 0 and d.step_sub is step  # no writer matched: nothing to renew
        with probe_node(ros_env, "world_probe") as probe:
            probe.create_publisher(Step, STEP_TOPIC, STEP_QOS)
            assert probe.spin_until(lambda: step.get_publisher_count() >= 1, 10.0)
            for _ in range(RENEW_SILENT_CHECKS):
                d.renew_stalled()
            assert d.step_sub is not step and d.renewed == 2 and d.silent_checks == 0
            assert [s.topic_name for s in n.subscriptions].count(STEP_TOPIC) == 1


def test_a_hello_the_writer_cannot_take_is_counted_and_said_again(ros_env):
    """At 1000 robots a HELLO once found the StepCommand writer's history full ("cannot publish data"): the
    node goes on, and the next announce says it again."""
    from rclpy._rclpy_pybind11 import RCLError

    with robot_node(ros_env) as n:
        d = n.driver

        class Full:  # the writer's answer when its history is full of unacknowledged samples
            def publish(self, _m):
                raise RCLError("Failed to publish: cannot publish data")
        real, d.pub = d.pub, Full()
        announce = Step(period=ANNOUNCE, announce=True, robot_ids=[0], hello_ids=[], ready_ids=[])
        d._announce(announce)
        d._announce(announce)
        assert d.start_send_failures == 2 and n.guard.total == 0
        d.pub = real
        d._announce(announce)
        assert d.start_send_failures == 2 and d.hellos == 3


def test_a_periods_wait_for_inputs_ends_at_once_when_the_process_is_told_to_stop():
    """A robot process waits up to lockstep_wait (10 wall s) for a period's inputs; a signal (rclpy's context shut
    down) ends that wait at once, so that it prints its summary before the launcher's SIGKILL."""
    from collabots_ros.nodes.lockstep import poll_until
    t0 = time.monotonic()
    assert not poll_until(lambda: False, t0 + 10.0, alive=lambda: time.monotonic() < t0 + 0.2)
    assert time.monotonic() - t0 < 2.0
    assert poll_until(lambda: True, t0 + 10.0, alive=lambda: False)  # what has come is still taken
    assert not poll_until(lambda: False, time.monotonic() + 0.1)  # and the deadline holds as before
