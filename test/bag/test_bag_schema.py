"""Schema text in rosbag2's layout, type hashes, QoS YAML, topic selection and remapping (no DDS)."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from collabots_ros.bag import qos as bag_qos
from collabots_ros.bag import schema
from collabots_ros.bag.topics import Remap, TopicFilter

SHARE = Path(sys.prefix) / "share"
SEP = "\n" + "=" * 80 + "\n"


def msg(pkg: str, name: str) -> str:
    return (SHARE / pkg / "msg" / f"{name}.msg").read_text()


def test_twist_definition_is_text_then_each_dependency_once():
    expected = msg("geometry_msgs", "Twist") + SEP + "MSG: geometry_msgs/Vector3\n" + msg("geometry_msgs", "Vector3")
    assert schema.message_definition("geometry_msgs/msg/Twist") == expected


def test_robot_state_dependencies_depth_first_sorted_per_level():
    text = schema.message_definition("collabots_msgs/msg/RobotState")
    headers = [line for line in text.split("\n") if line.startswith("MSG: ")]
    # RobotState's own deps sorted: collabots_msgs/Header (spelled "Header" in the field, so prefixed with
    # the package), geometry_msgs/Pose, geometry_msgs/Twist; each expanded right after it
    # (Header -> builtin_interfaces/Time; Pose -> Point, Quaternion; Twist -> Vector3)
    assert headers == ["MSG: collabots_msgs/Header", "MSG: builtin_interfaces/Time", "MSG: geometry_msgs/Pose",
                       "MSG: geometry_msgs/Point", "MSG: geometry_msgs/Quaternion", "MSG: geometry_msgs/Twist",
                       "MSG: geometry_msgs/Vector3"]
    assert text.startswith(msg("collabots_msgs", "RobotState"))
    parts = schema.split_definition(text, "collabots_msgs/msg/RobotState")
    assert parts["collabots_msgs/msg/Header"] == msg("collabots_msgs", "Header")
    assert parts["collabots_msgs/msg/RobotState"] == msg("collabots_msgs", "RobotState")


def test_dependency_parser_follows_rosbag2_regex():
    text = ("# a comment naming foo_msgs/Bar\nuint8 KIND=2\nstd_msgs/Header header\nPoint[] pts  # relative\n"
            "geometry_msgs/Twist[4] fixed\nstring<=5 bounded\nint32[<=3] small\nbuiltin_interfaces/Time t\n")
    assert schema.msg_dependencies(text, "geometry_msgs") == [
        "builtin_interfaces/Time", "geometry_msgs/Point", "geometry_msgs/Twist", "std_msgs/Header"]


def test_type_hash_is_the_installed_json():
    data = json.loads((SHARE / "nav_msgs" / "msg" / "Odometry.json").read_text())
    want = [h["hash_string"] for h in data["type_hashes"] if h["type_name"] == "nav_msgs/msg/Odometry"][0]
    assert schema.type_hash("nav_msgs/msg/Odometry") == want and want.startswith("RIHS01_")
    assert schema.type_hash("nosuch_msgs/msg/Nothing") == ""


def test_missing_type_and_bad_name_are_clear():
    with pytest.raises(schema.MissingTypeError, match="nosuch_msgs"):
        schema.message_definition("nosuch_msgs/msg/Nothing")
    with pytest.raises(schema.MissingTypeError, match="nosuch_msgs/msg/Nothing"):
        schema.import_message_type("nosuch_msgs/msg/Nothing")
    with pytest.raises(ValueError, match="not 'pkg/msg/Type'"):
        schema.TypeName.parse("no slash")


def test_qos_dump_is_rosbag2_block_yaml_and_parses_back():
    p = bag_qos.default_profile()
    p.update(deadline=dict(bag_qos.INFINITE), depth=7, reliability="best_effort")
    text = bag_qos.dump_profiles([p])
    assert text.splitlines()[:6] == ["- history: keep_last", "  depth: 7", "  reliability: best_effort",
                                     "  durability: volatile", "  deadline:", "    sec: 9223372036"]
    assert text.endswith("  avoid_ros_namespace_conventions: false")
    assert bag_qos.parse_profiles(text) == [p]


def test_qos_parse_accepts_version8_integers_and_rejects_junk():
    old = "- history: 1\n  depth: 5\n  reliability: 2\n  durability: 1\n  liveliness: 1\n"
    (p,) = bag_qos.parse_profiles(old)
    assert (p["history"], p["reliability"], p["durability"], p["liveliness"]) == (
        "keep_last", "best_effort", "transient_local", "automatic")
    with pytest.raises(ValueError, match="reliability"):
        bag_qos.parse_profiles("- reliability: sometimes\n")
    with pytest.raises(ValueError, match="YAML list"):
        bag_qos.parse_profiles("history: keep_last")


def test_adapt_request_and_offer_like_rosbag2():
    rel, be = bag_qos.default_profile(), dict(bag_qos.default_profile(), reliability="best_effort")
    tl = dict(bag_qos.default_profile(), durability="transient_local")
    assert bag_qos.adapt_request([rel, be], 50)["reliability"] == "best_effort"
    assert bag_qos.adapt_request([tl, tl], 50)["durability"] == "transient_local"
    assert bag_qos.adapt_request([tl, rel], 50)["durability"] == "volatile"
    offered = dict(tl, history="unknown", depth=0)
    assert bag_qos.adapt_offer([offered], depth=100) == dict(tl, history="keep_last", depth=100)
    assert bag_qos.adapt_offer([tl, be])["reliability"] == "reliable"  # mixed: rosbag2's default


def test_topic_filter_defaults_to_the_swarm_topics():
    f = TopicFilter()
    for t in ("/clock", "/swarm/pose", "/swarm/chirp", "/world/status", "/robot_12/odom", "/robot_3/ground"):
        assert f.matches(t), t
    for t in ("/rosout", "/parameter_events", "/robot_3/debug", "/robot_3/odom/extra"):
        assert not f.matches(t), t
    g = TopicFilter(include=(), exclude=("/robot_*",))
    assert g.matches("/rosout") and not g.matches("/robot_1/odom")
    with pytest.raises(ValueError, match="absolute"):
        TopicFilter(include=("swarm/pose",))


def test_remap_topic_and_namespace():
    r = Remap.parse(["/swarm/pose:=/old/pose", "/robot_3:=/replay/robot_3"])
    assert r.apply("/swarm/pose") == "/old/pose"
    assert r.apply("/robot_3/odom") == "/replay/robot_3/odom"
    assert r.apply("/robot_30/odom") == "/robot_30/odom"  # a namespace is a whole path segment
    with pytest.raises(ValueError, match="FROM:=TO"):
        Remap.parse(["/a=/b"])
