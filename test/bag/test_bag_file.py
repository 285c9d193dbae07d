"""BagWriter / BagReader on files (no DDS): layout, independent reading with rosbags, split, recovery,
third-party files and `bag info` errors."""
from __future__ import annotations

import pytest
import yaml
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from bag_publisher import TYPES, make, topic_of
from collabots_ros.bag import info, qos as bag_qos, recover, schema
from collabots_ros.bag.reader import BagError, BagReader
from collabots_ros.bag.writer import BagWriter

T0 = 1_797_000_000_000_000_000
KINDS = ("pose", "odom", "proximity", "cmd_vel")


def known_stream(robots: int = 3, per_kind: int = 40):
    """(topic, kind, robot, k, bytes, log_time) in log-time order; 4 types, several publishers."""
    out = []
    for k in range(per_kind):
        for r in range(1, robots + 1):
            for i, kind in enumerate(KINDS):
                t = T0 + k * 10_000_000 + r * 100_000 + i * 1000
                out.append((topic_of(kind, r), kind, r, k, serialize_message(make(kind, r, k)), t))
    return out


def write_stream(path, stream, **kw):
    profile = dict(bag_qos.default_profile(), history="unknown", depth=0, deadline=dict(bag_qos.INFINITE))
    with BagWriter(path, **kw) as w:
        for topic, kind, _r, _k, _data, _t in stream:
            w.add_topic(topic, type_name(kind), [profile])
        for seq, (topic, _kind, _r, _k, data, t) in enumerate(stream):
            w.write(topic, data, log_time=t, publish_time=t - 500, sequence=seq)
    return w


def type_name(kind: str) -> str:
    cls = TYPES[kind]
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


def test_messages_come_back_byte_identical_in_order_with_schemas_and_metadata(tmp_path):
    stream = known_stream()
    path = tmp_path / "known.mcap"
    write_stream(path, stream, chunk_size=4096)
    got = list(BagReader(path).messages())
    assert [(m.topic, m.data, m.log_time, m.publish_time) for m in got] == \
        [(s[0], s[4], s[5], s[5] - 500) for s in stream]
    with open(path, "rb") as f:  # the layout itself, read with the mcap library
        r = make_reader(f)
        assert r.get_header().profile == "ros2"
        summary = r.get_summary()
        assert summary.statistics.message_count == len(stream)
        assert len(summary.chunk_indexes) > 5 and {c.compression for c in summary.chunk_indexes} == {"zstd"}
        assert sorted(s.name for s in summary.schemas.values()) == sorted(type_name(k) for k in KINDS)
        for sc in summary.schemas.values():
            assert sc.encoding == "ros2msg" and sc.data.decode() == schema.message_definition(sc.name)
        for ch in summary.channels.values():
            sc = summary.schemas[ch.schema_id]
            assert ch.message_encoding == "cdr"
            assert ch.metadata["topic_type_hash"] == schema.type_hash(sc.name)
            assert bag_qos.parse_profiles(ch.metadata["offered_qos_profiles"])[0]["history"] == "unknown"
        (md,) = [m for m in r.iter_metadata()]
        meta = yaml.safe_load(md.metadata["serialized_metadata"])
        assert md.name == "rosbag2" and meta["version"] == 9 and meta["message_count"] == len(stream)
    (fs,) = BagReader(path).files  # our reader finds the same record through the summary's index
    assert yaml.safe_load(fs.metadata["rosbag2"]["serialized_metadata"]) == meta


def test_rosbags_reads_and_decodes_every_message_with_its_own_type_system(tmp_path):
    stream = known_stream(robots=2, per_kind=10)
    path = tmp_path / "indep.mcap"
    write_stream(path, stream, compression="lz4")
    store = get_typestore(Stores.EMPTY)
    with RosbagsReader(path) as rr:
        for c in rr.connections:  # our schema text is the only source of the types
            store.register(get_types_from_msg(c.msgdef.data, c.msgtype))
        decoded = [(c.topic, store.deserialize_cdr(raw, c.msgtype)) for c, _t, raw in rr.messages()]
        assert {c.topic: c.ext.offered_qos_profiles[0].depth for c in rr.connections}  # QoS parsed
    assert len(decoded) == len(stream)
    for (topic, m), (s_topic, kind, r, k, _d, _t) in zip(decoded, stream):
        assert topic == s_topic
        if kind == "pose":
            assert (m.robot_id, m.x, m.links.tolist(), m.header.frame_id) == (r, r + k * 0.01, [r, k], "world")
        elif kind == "odom":
            assert (m.child_frame_id, m.pose.pose.position.x) == (f"robot_{r}", k * 0.05)
        elif kind == "proximity":
            assert m.ranges.tolist() == [float(r), float(k)] * 4
        else:
            assert (m.linear.x, m.angular.z) == (k * 0.001, float(r))


def test_split_by_duration_and_size_into_a_rosbag2_directory(tmp_path):
    stream = known_stream(robots=2, per_kind=50)  # 0.5 s of log time
    w = write_stream(tmp_path / "by_time", stream, split_duration=0.1, chunk_size=2048)
    assert len(w.files) == 5
    meta = yaml.safe_load((tmp_path / "by_time" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["relative_file_paths"] == [f"by_time_{i}.mcap" for i in range(5)]
    assert sum(f["message_count"] for f in meta["files"]) == len(stream) == meta["message_count"]
    assert [m.data for m in BagReader(tmp_path / "by_time").messages()] == [s[4] for s in stream]
    # the plain read of a directory goes through rosbags' reader: the same messages, log times and order
    r = BagReader(tmp_path / "by_time")
    ours = [(m.topic, m.log_time, m.data) for m in r.messages()]
    plain = list(r.messages(publish_times=False))
    assert [(m.topic, m.log_time, m.data) for m in plain] == ours and {m.publish_time for m in plain} == {None}
    start, odom = stream[len(stream) // 2][2], [t for t in r.topics if "odom" in t]
    assert ([(m.topic, m.log_time) for m in r.messages(odom, start, publish_times=False)]
            == [(m.topic, m.log_time) for m in r.messages(odom, start)] != [])
    # a chunk damaged after opening (the summary still checks out) raises BagError, one line, either way
    f = tmp_path / "by_time" / "by_time_2.mcap"
    data = bytearray(f.read_bytes())
    data[len(data) // 3] ^= 0xFF
    f.write_bytes(bytes(data))
    for publish_times in (True, False):
        with pytest.raises(BagError, match="by_time.*damaged chunk") as err:
            list(BagReader(tmp_path / "by_time").messages(publish_times=publish_times))
        assert "\n" not in str(err.value)
    w = write_stream(tmp_path / "by_size", stream, split_size=20_000, chunk_size=2048)
    assert len(w.files) >= 2 and all(f.path.stat().st_size < 40_000 for f in w.files)
    assert BagReader(tmp_path / "by_size").message_count == len(stream)
    with pytest.raises(ValueError, match="bag directory"):
        BagWriter(tmp_path / "x.mcap", split_size=1000)


def test_a_cut_file_yields_its_complete_chunks_and_a_corrupt_chunk_is_skipped(tmp_path, capsys):
    stream = known_stream()
    path = tmp_path / "full.mcap"
    write_stream(path, stream, chunk_size=4096)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(BagError) as err:
        BagReader(cut)
    assert "\n" not in str(err.value) and "readable with recovery" in str(err.value)
    rec = BagReader(cut, recover=True)
    got = [m.data for m in rec.messages()]
    assert 0 < len(got) < len(stream) and got == [s[4] for s in stream[: len(got)]]  # a clean prefix

    assert info.main([str(cut)]) == 1
    out = capsys.readouterr()
    assert out.err.count("\n") == 1 and "cut.mcap" in out.err and f"{len(got)} messages" in out.err
    assert info.main([str(cut), "--recover"]) == 0
    assert f"Messages:          {len(got)}" in capsys.readouterr().out

    # flip bytes inside the second chunk: it fails its CRC, every chunk after it still comes back
    with open(path, "rb") as f:
        index = make_reader(f).get_summary().chunk_indexes
    for k, expect_messages in ((1, True), (0, False)):
        bad = bytearray(data)
        mid = index[k].chunk_start_offset + index[k].chunk_length // 2
        bad[mid:mid + 8] = bytes(8) if bad[mid:mid + 8] != bytes(8) else b"\xff" * 8
        damaged = tmp_path / f"damaged{k}.mcap"
        damaged.write_bytes(bytes(bad[: len(data) * 3 // 4]))
        rec = BagReader(damaged, recover=True)
        assert rec.files[0].damaged_chunks == 1
        if expect_messages:
            assert rec.message_count > len(got) // 2 and rec.files[0].chunks > 10
        else:  # the first chunk held every schema and channel and the summary is cut off: nothing to name
            assert rec.message_count == 0 and "channel or schema is missing" in rec.files[0].dropped[0]

    out_path = tmp_path / "recovered.mcap"
    assert recover.main([str(cut), str(out_path)]) == 0
    assert [m.data for m in BagReader(out_path).messages()] == got


def test_bag_info_prints_counts_and_rejects_garbage(tmp_path, capsys):
    stream = known_stream(robots=2, per_kind=5)
    path = tmp_path / "small.mcap"
    write_stream(path, stream)
    assert info.main([str(path)]) == 0
    out = capsys.readouterr().out
    assert f"Messages:          {len(stream)}" in out and "Compression:       zstd" in out
    assert "Topic: /swarm/pose | Type: collabots_msgs/msg/RobotState | Count: 10 |" in out
    assert "Type: nav_msgs/msg/Odometry | Count: 10 | Topics: 2" in out
    # first: k=0, robot 1, pose; last: k=4 (40 ms), robot 2 (+0.1 ms), cmd_vel (+3 us)
    assert "Duration:          0.040103000s" in out
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"this is not an mcap file at all" * 10)
    for args in ([str(garbage)], [str(tmp_path / "missing.mcap")], [str(tmp_path / "empty_dir")]):
        (tmp_path / "empty_dir").mkdir(exist_ok=True)
        assert info.main(args) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("bag info: ") and "Traceback" not in err


def third_party_bag(path, chunk_size: int = 200, compression=CompressionType.LZ4, msgtype="std_msgs/msg/String",
                    count: int = 30, period_ns: int = 50_000_000):
    """A bag as another rosbag2 writer would make it, with the plain mcap library only."""
    from std_msgs.msg import String
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=chunk_size, compression=compression)
        w.start(profile="ros2", library="third-party")
        sid = w.register_schema(msgtype, "ros2msg", schema.message_definition("std_msgs/msg/String").encode())
        qos = bag_qos.dump_profiles([bag_qos.default_profile()])
        cid = w.register_channel("/chatter", "cdr", sid, {"offered_qos_profiles": qos, "topic_type_hash": ""})
        datas = []
        for i in range(count):
            data = serialize_message(String(data=f"message {i}"))
            datas.append(data)
            w.add_message(cid, log_time=T0 + i * period_ns, data=data, publish_time=T0 + i * period_ns)
        w.finish()
    return datas


def test_third_party_file_reads(tmp_path):
    path = tmp_path / "theirs.mcap"
    datas = third_party_bag(path)
    r = BagReader(path)
    assert r.topics["/chatter"].type == "std_msgs/msg/String" and r.compression == {"lz4"}
    assert r.topics["/chatter"].offered_qos_profiles == [bag_qos.default_profile()]
    assert [m.data for m in r.messages()] == datas
    assert [m.data for m in r.messages(start_time=T0 + 10 * 50_000_000)] == datas[10:]
