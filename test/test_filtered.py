"""MovingFilter: a moved box is a new set of subscriptions; the old set lives `grace` s, then goes."""
import rclpy
from collabots_msgs.msg import Chirp, RobotState

from collabots_ros.neighbourhood import FilterBox
from collabots_ros.nodes.filtered import MovingFilter, Topic


def _node(ros_env: dict):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(ros_env["ROS_DOMAIN_ID"]))  # a leased domain: no cross-talk
    return ctx, rclpy.create_node("filtered_test", context=ctx)


def test_moved_box_resubscribes_and_retires_the_old_set_after_grace(ros_env):
    ctx, node = _node(ros_env)
    now = [0.0]
    try:
        topics = [Topic(RobotState, "/t/a", lambda m: None, 10), Topic(Chirp, "/t/b", lambda m: None, 10)]
        mf = MovingFilter(node, topics, FilterBox(1.5, 0.5), use_filter=True, grace=1.0, clock=lambda: now[0])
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
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def test_without_filter_subscribes_once_and_never_again(ros_env):
    ctx, node = _node(ros_env)
    try:
        base = len(list(node.subscriptions))
        mf = MovingFilter(node, [Topic(RobotState, "/t/a", lambda m: None, 10)], FilterBox(1.5, 0.5), use_filter=False)
        assert mf.update(0.0, 0.0)
        assert not mf.update(5.0, 5.0)
        assert len(list(node.subscriptions)) == base + 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def test_resized_box_resubscribes_at_the_next_position_without_moving(ros_env):
    ctx, node = _node(ros_env)
    try:
        box = FilterBox(1.5, 0.5)
        mf = MovingFilter(node, [Topic(RobotState, "/t/a", lambda m: None, 10)], box, use_filter=True, grace=1.0)
        assert mf.update(1.0, 1.0) and not mf.update(1.0, 1.0)
        old = list(mf.current)
        box.resize(3.0, 0.5)  # comm_range set at run time
        assert mf.update(1.0, 1.0) and not set(mf.current) & set(old)
        assert box.parameters() == ["-2.500000", "4.500000", "-2.500000", "4.500000"] and box.updates == 2
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
