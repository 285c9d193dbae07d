"""The Foxglove layout and the demo bag agree; config/markers.yaml says what the node declares."""
from __future__ import annotations

import json
import re
from pathlib import Path

import yaml

from collabots_ros.specs.markers import MARKERS_PARAMS
from collabots_ros.nodes.measure import ORDERING_TOPIC, VELOCITY_TOPIC
from collabots_ros.viz.markers import LIVE_NAMESPACES, STATIC_NAMESPACES

ROOT = Path(__file__).resolve().parents[2]
LAYOUT = ROOT / "config" / "foxglove" / "swarm.json"
DEMO = ROOT / "bags" / "default_demo.mcap"


def layout_topics(layout: dict) -> set[str]:
    """Every topic a panel reads: 3D panels' topics, plots' message paths (topic before the first '.')."""
    topics = set()
    for cfg in layout["configById"].values():
        topics |= set(cfg.get("topics", {}))
        for path in cfg.get("paths", []):
            topics.add(re.match(r"^(/[^.\[{]+)", path["value"]).group(1))
    return topics


def panel_ids(node) -> list[str]:
    if isinstance(node, str):
        return [node]
    return panel_ids(node["first"]) + panel_ids(node["second"])


def test_layout_is_valid_json_with_a_3d_panel_and_both_plots():
    layout = json.loads(LAYOUT.read_text())
    ids = panel_ids(layout["layout"])
    assert sorted(ids) == sorted(layout["configById"])
    assert any(i.startswith("3D!") for i in ids)
    assert layout_topics(layout) == {"/swarm/markers", ORDERING_TOPIC, VELOCITY_TOPIC}
    three_d = next(cfg for i, cfg in layout["configById"].items() if i.startswith("3D!"))
    assert three_d["followTfFrame"] == "world"


def test_layout_topics_are_in_the_demo_bag_with_the_types_foxglove_expects():
    from rosbags.highlevel import AnyReader
    with AnyReader([DEMO]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections if c.msgcount}
        wanted = layout_topics(json.loads(LAYOUT.read_text()))
        assert wanted <= set(types), f"missing from {DEMO.name}: {wanted - set(types)}"
        assert types["/swarm/markers"] == "visualization_msgs/msg/MarkerArray"
        assert types[ORDERING_TOPIC] == types[VELOCITY_TOPIC] == "std_msgs/msg/Float64"
        conns = [c for c in reader.connections if c.topic == "/swarm/markers"]
        arrays = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=conns)]
        deltas = [reader.deserialize(raw, c.msgtype).data for c, _, raw in
                  reader.messages(connections=[c for c in reader.connections if c.topic == ORDERING_TOPIC])]
    assert len(arrays) > 100
    seen = {m.ns for a in arrays for m in a.markers}
    assert set(STATIC_NAMESPACES) - {"zones"} <= seen  # the default scenario has no difficult zones
    assert {"robots", "headings", "chirps"} <= seen <= set(STATIC_NAMESPACES) | set(LIVE_NAMESPACES)
    bodies = {m.id for a in arrays for m in a.markers if m.ns == "robots"}
    assert bodies == set(range(12))
    assert max(deltas) >= 0.8  # the demo's perimeter formed


def test_config_markers_yaml_holds_every_declared_default():
    doc = yaml.safe_load((ROOT / "config" / "markers.yaml").read_text())
    values = doc["/**"]["ros__parameters"]
    assert values == {s.name: s.default for s in MARKERS_PARAMS}
    for s in MARKERS_PARAMS:
        if s.lo is not None and not isinstance(s.default, (bool, str)):
            assert s.lo <= s.default <= s.hi, s.name
