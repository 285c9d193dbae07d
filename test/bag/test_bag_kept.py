"""bags/default_demo.mcap is a real recording of the default scenario: every schema in it is the installed
.msg definition, or the one from before the message bounds (docs/messages.md), which differs only in
the bounds and in std_msgs/Header where collabots_msgs/Header is now (the same CDR layout); every
message decodes into today's types."""
import re
from pathlib import Path

from rclpy.serialization import deserialize_message

from collabots_ros.bag.reader import BagReader
from collabots_ros.bag.schema import (
    import_message_type,
    message_definition,
    split_definition,
)

BAG = Path(__file__).resolve().parents[2] / "bags" / "default_demo.mcap"


def unbounded(text: str) -> str:
    """A root .msg text without bounds, comments and alignment, with our Header spelled as before."""
    text = re.sub(r"^Header ", "std_msgs/Header ", re.sub(r"<=\d+", "", text), flags=re.MULTILINE)
    lines = (line.split("#")[0].split() for line in text.splitlines())
    return "\n".join(" ".join(words) for words in lines if words)


def test_kept_bag_matches_the_message_definitions_and_decodes():
    reader = BagReader(BAG)
    topics = reader.topics
    assert {"/clock", "/swarm/pose", "/world/ground_truth", "/robot_0/odom", "/robot_11/cmd_vel"} <= set(topics)
    for t in topics.values():
        now = message_definition(t.type)
        if t.message_definition != now:
            assert t.type.startswith("collabots_msgs/"), f"{t.name}: stale schema ({t.type}); run make bag"
            old = split_definition(t.message_definition, t.type)[t.type]
            assert unbounded(old) == unbounded(split_definition(now, t.type)[t.type]), t.name
    counts: dict[str, int] = {}
    for m in reader.messages():
        topic = m.topic
        msg = deserialize_message(m.data, import_message_type(topics[topic].type))
        counts[topic] = counts.get(topic, 0) + 1
        if topic == "/swarm/pose":
            assert 0 <= msg.robot_id < 12 and len(msg.links) <= 16
    assert counts["/swarm/pose"] > 1000 and BAG.stat().st_size < 8e6
