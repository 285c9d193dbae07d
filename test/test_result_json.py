"""result.json: standard JSON (no NaN/Infinity) and only robots that exist (no spoofed ids)."""
import json
import math

import rclpy
from collabots_msgs.msg import RobotState, SwarmGroundTruth

from collabots_ros.metrics.measurement import Measurement, Topology
from collabots_ros.nodes.measure import MeasureNode
from collabots_ros.launcher.results import strict_json


def _no_constants(name):
    raise AssertionError(f"non-standard JSON constant {name}")


def test_infinity_and_nan_become_null():
    m = Measurement(Topology(0.0, 0.0, 1.0, 0.1, 0.5, v_max=0.2))
    m.remember_positions(9.0, {0: (0.0, 0.0)})
    m.learned(0, 9.5, False, comm_range=1.5)  # nobody to learn from: nearest informer is infinitely far
    assert m.learned_how[0]["nearest_informer"] == math.inf
    doc = {"learned": {str(k): v for k, v in m.learned_how.items()}, "x": [1.0, math.nan], "t": (2.0,)}
    text = json.dumps(strict_json(doc), allow_nan=False)
    back = json.loads(text, parse_constant=_no_constants)
    assert back == {"learned": {"0": {"t": 9.5, "by_itself": False, "nearest_informer": None, "in_range": False}},
                    "x": [1.0, None], "t": [2.0]}


def test_poses_from_ids_no_robot_has_are_not_counted(ros_env, monkeypatch):
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")  # the node is fed directly: no peers
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(ros_env["ROS_DOMAIN_ID"]))
    try:
        node = MeasureNode(Topology(0.0, 0.0, 1.0, 0.1, 0.5, v_max=0.2), 0.8, context=ctx,
                           start_parameter_services=False)
        truth = SwarmGroundTruth(robot_ids=[0, 1, 2], x=[0.0, 1.0, 2.0], y=[0.0] * 3, yaw=[0.0] * 3,
                                 vx=[0.0] * 3, vy=[0.0] * 3)
        truth.header.stamp.sec = 5
        node._on_truth(truth)
        for rid in (1, 900, 901, 902):
            pose = RobotState(robot_id=rid, x=0.8, y=0.8, layer=RobotState.LAYER_PERIMETER, target_known=True)
            pose.header.stamp.sec = 6
            node._on_pose(pose)
        assert set(node.m.layers) == {1} and set(node.m.learned_how) == {1}
        assert sum(node.m.layer_counts().values()) <= 3
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
