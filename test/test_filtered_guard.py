"""The raw take (FanOut, MovingFilter): oversized or malformed samples are refused and counted, never delivered."""
import rclpy
from collabots_msgs.msg import PheromoneDeposit
from rclpy.serialization import serialize_message

from collabots_ros.trust.neighbourhood import FilterBox
from collabots_ros.nodes.filtered import FanOut
from collabots_ros.nodes.screen import MAX_SAMPLE_BYTES, Topic


def test_oversized_and_malformed_samples_are_refused(ros_env, monkeypatch):
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")  # fed directly: no peers needed
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(ros_env["ROS_DOMAIN_ID"]))
    try:
        node = rclpy.create_node("guard", context=ctx, start_parameter_services=False)
        got, rejected = [], []
        fan = FanOut()
        fan.join(node, [Topic(PheromoneDeposit, "/t/dep", got.append, 10)], FilterBox(1.5, 0.5),
                 on_reject=rejected.append).update(0.0, 0.0)
        take = fan.subscriptions[0].callback
        full = PheromoneDeposit(sender_id=3, deposit_id="3:1", path=list(range(1024)), edge_from=list(range(1023)),
                                edge_to=list(range(1, 1024)), amounts=[0.5] * 1023)
        good = serialize_message(full)
        assert len(good) < MAX_SAMPLE_BYTES  # the largest legitimate deposit fits
        take(good)
        take(good[:40])                      # cut off inside the header
        take(b"\x00\x01\x00\x00" + b"\xff" * 8)  # a length field past the end
        take(b"\x00\x01\x00\x00" + bytes(MAX_SAMPLE_BYTES))
        assert [m.deposit_id for m in got] == ["3:1"] and len(got[0].path) == 1024
        assert rejected == ["malformed sample", "malformed sample", "oversized sample"]
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
