"""bags/default_demo.mcap is a real recording of the default scenario, current with the message
definitions: every schema in it equals the installed .msg text and every message decodes."""
from pathlib import Path

from rclpy.serialization import deserialize_message

from collabots_ros.bag.reader import BagReader
from collabots_ros.bag.schema import import_message_type, message_definition

BAG = Path(__file__).resolve().parents[2] / "bags" / "default_demo.mcap"


def test_kept_bag_matches_the_message_definitions_and_decodes():
    reader = BagReader(BAG)
    topics = reader.topics
    assert {"/clock", "/swarm/pose", "/world/ground_truth", "/robot_0/odom", "/robot_11/cmd_vel"} <= set(topics)
    for t in topics.values():
        assert t.message_definition == message_definition(t.type), f"{t.name}: stale schema ({t.type}); run make bag"
    counts: dict[str, int] = {}
    for m in reader.messages():
        topic = m.topic
        msg = deserialize_message(m.data, import_message_type(topics[topic].type))
        counts[topic] = counts.get(topic, 0) + 1
        if topic == "/swarm/pose":
            assert 0 <= msg.robot_id < 12
    assert counts["/swarm/pose"] > 1000 and BAG.stat().st_size < 8e6
