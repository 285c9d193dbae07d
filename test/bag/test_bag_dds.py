"""record and replay as real processes over DDS: nothing lost at the swarm's rate, Ctrl-C and hard kill,
record -> replay -> record again with the same bytes and timing, third-party bags, clear errors."""
from __future__ import annotations

import json
import os
import signal
import statistics
import sys
import time
from pathlib import Path

import pytest
from bag_publisher import make, read_dump, topic_of
from rclpy.serialization import deserialize_message
from test_bag_file import T0, third_party_bag

from collabots_ros.bag.reader import BagError, BagReader

HERE = Path(__file__).resolve().parent
PUBLISHER = str(HERE / "bag_publisher.py")


def record_cmd(out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "collabots_ros.nodes.recorder", "-o", str(out), *extra]


def replay_cmd(bag: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "collabots_ros.nodes.replay", str(bag), "--progress-period", "0.5", *extra]


def wait_for(pred, timeout: float, what: str) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def finish(child, timeout: float = 60.0) -> int:
    child.proc.wait(timeout=timeout)
    child.expected_exit = True
    return child.proc.returncode


def interrupt(child, sig=signal.SIGINT, timeout: float = 15.0) -> int:
    os.killpg(child.pid, sig)
    return finish(child, timeout)


def published_counts(child) -> dict[str, int]:
    lines = [line for line in child.log_tail(5).splitlines() if line.startswith("{")]
    assert lines, f"publisher printed no counts:\n{child.log_tail(20)}"
    return json.loads(lines[-1])


def by_topic(reader: BagReader) -> dict[str, list]:
    out: dict[str, list] = {}
    for m in reader.messages():
        out.setdefault(m.topic, []).append(m)
    return out


def assert_streams_intact(topics: dict[str, list], sent: list[tuple[str, bytes]], prefix_only: bool = False) -> None:
    """Per topic, the recorded bytes are the sent bytes in the order sent (a prefix of them if asked)."""
    want: dict[str, list[bytes]] = {}
    for topic, data in sent:
        want.setdefault(topic, []).append(data)
    for topic, datas in want.items():
        got = [m.data for m in topics.get(topic, [])]
        assert got == (datas[: len(got)] if prefix_only else datas), topic
    assert set(topics) <= set(want)


def decoded_stream_ok(topics: dict[str, list], robots: int) -> None:
    """Independently of the bytes: each robot's messages decode to make(kind, robot, 0..n-1)."""
    from collabots_msgs.msg import RobotState
    from nav_msgs.msg import Odometry
    for r in range(1, robots + 1):
        poses = [deserialize_message(m.data, RobotState) for m in topics["/swarm/pose"]]
        mine = [p for p in poses if p.robot_id == r]
        assert mine == [make("pose", r, k) for k in range(len(mine))] and mine
        odom = [deserialize_message(m.data, Odometry) for m in topics[topic_of("odom", r)]]
        assert odom == [make("odom", r, k) for k in range(len(odom))] and odom


def test_full_rate_nothing_lost_and_sigint_finalizes(tmp_path, ros_env, procs):
    out = tmp_path / "full.mcap"
    rec = procs.start("record", record_cmd(out), env=ros_env)
    dump = tmp_path / "sent.bin"
    pub = procs.start("publisher", [sys.executable, PUBLISHER, "--robots", "12", "--duration", "3",
                                    "--dump", str(dump)], env=ros_env)
    assert finish(pub) == 0, pub.log_tail(20)
    sent = published_counts(pub)
    assert sum(sent.values()) >= 0.9 * 12 * 35 * 3  # 12 robots x (5 + 20 + 10 Hz) x 3 s
    assert interrupt(rec) == 0, rec.log_tail(20)
    reader = BagReader(out)  # finalized: summary and statistics present
    assert {t: reader.topics[t].message_count for t in sent} == sent
    assert reader.message_count == sum(sent.values())
    topics = by_topic(reader)
    assert_streams_intact(topics, read_dump(dump))
    decoded_stream_ok(topics, robots=12)
    assert "recorded %d messages" % reader.message_count in rec.log_tail(3)


def test_hard_kill_leaves_complete_chunks_readable(tmp_path, ros_env, procs):
    out = tmp_path / "killed.mcap"
    rec = procs.start("record", record_cmd(out, "--chunk-interval", "0.3"), env=ros_env)
    dump = tmp_path / "sent.bin"
    pub = procs.start("publisher", [sys.executable, PUBLISHER, "--robots", "2", "--duration", "4",
                                    "--dump", str(dump)], env=ros_env)
    wait_for(lambda: "recording /swarm/pose" in rec.log_tail(40), 30, "the recorder to subscribe")
    time.sleep(2.0)
    assert interrupt(rec, signal.SIGKILL) == -signal.SIGKILL
    with pytest.raises(BagError, match="readable with recovery"):
        BagReader(out)
    recovered = BagReader(out, recover=True)
    assert recovered.message_count >= 2 * 35 * 1.0  # at least a second of the two robots' streams
    assert finish(pub) == 0
    assert_streams_intact(by_topic(recovered), read_dump(dump), prefix_only=True)


def test_record_replay_record_again_same_bytes_in_order(tmp_path, ros_env, procs):
    """Recorded, replayed and recorded again: the same messages, byte for byte, in the same order (how well
    replay keeps their timing: test/timings.py replay and bench/bench_bag.py)."""
    first, second = tmp_path / "first.mcap", tmp_path / "second.mcap"
    rec = procs.start("record1", record_cmd(first), env=ros_env)
    pub = procs.start("publisher", [sys.executable, PUBLISHER, "--robots", "2", "--duration", "2",
                                    "--kinds", "pose", "odom"], env=ros_env)
    assert finish(pub) == 0
    assert interrupt(rec) == 0
    rec2 = procs.start("record2", record_cmd(second), env=ros_env)
    play = procs.start("replay", replay_cmd(first, "--wait-for-subscribers", "20"), env=ros_env)
    assert finish(play) == 0, play.log_tail(20)
    assert "published" in play.log_tail(3)
    assert interrupt(rec2) == 0
    a, b = by_topic(BagReader(first)), by_topic(BagReader(second))
    assert set(a) == set(b) and len(a) == 3
    for topic in a:
        assert [m.data for m in b[topic]] == [m.data for m in a[topic]], topic


def test_third_party_bag_plays_with_rate_remap_and_clock(tmp_path, ros_env, procs):
    theirs, ours = tmp_path / "theirs.mcap", tmp_path / "ours.mcap"
    datas = third_party_bag(theirs, count=20, period_ns=100_000_000)  # 2 s of /chatter at 10 Hz
    rec = procs.start("record", record_cmd(ours, "--topics", "/swarm/chatter", "/clock"), env=ros_env)
    play = procs.start("replay", replay_cmd(theirs, "--rate", "2", "--remap", "/chatter:=/swarm/chatter",
                                            "--clock", "20", "--wait-for-subscribers", "20", "--delay", "1"),
                       env=ros_env)
    assert finish(play) == 0, play.log_tail(20)
    assert interrupt(rec) == 0
    got = by_topic(BagReader(ours))
    # Fast DDS pads a serialized payload to a multiple of 4 bytes on the wire (rosbag2 records the same)
    assert [m.data for m in got["/swarm/chatter"]] == [d + bytes(-len(d) % 4) for d in datas]
    gaps = [(y.log_time - x.log_time) / 1e6 for x, y in zip(got["/swarm/chatter"], got["/swarm/chatter"][1:])]
    # 100 ms apart in the bag, played at 2x: about 50 ms, told apart from 1x (100) and from unpaced (~0); the
    # timing error itself is a bench figure (bench/bench_bag.py)
    assert 25.0 < statistics.median(gaps) < 80.0, gaps
    from rosgraph_msgs.msg import Clock
    clocks = [deserialize_message(m.data, Clock).clock for m in got["/clock"]]
    ns = [c.sec * 1_000_000_000 + c.nanosec for c in clocks]
    assert len(ns) >= 10 and ns == sorted(ns) and T0 <= ns[0] and ns[-1] <= T0 + 2_000_000_000


def test_replay_errors_are_one_line_and_ctrl_c_stops(tmp_path, ros_env, procs):
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 40)
    unknown = tmp_path / "unknown.mcap"
    third_party_bag(unknown, msgtype="unknown_msgs/msg/Thing")
    for name, bag, needle in (("garbage", garbage, "garbage.mcap"), ("unknown", unknown, "unknown_msgs/msg/Thing"),
                              ("missing", tmp_path / "nope.mcap", "no such file")):
        child = procs.start(name, replay_cmd(bag), env=ros_env)
        assert finish(child) == 2  # a bad input: one line, exit 2
        log = child.log_tail(20)
        assert needle in log and "Traceback" not in log and log.strip().count("\n") == 0, log
    loop = tmp_path / "loop.mcap"
    third_party_bag(loop, count=10)
    child = procs.start("looping", replay_cmd(loop, "--loop"), env=ros_env)
    wait_for(lambda: "bag time" in child.log_tail(5), 20, "replay progress")
    assert interrupt(child) == 0  # within interrupt()'s hang guard; how fast: test/timings.py replay
    assert "(stopped)" in child.log_tail(2)


def test_replay_of_a_bag_damaged_part_way_says_how_far_it_got(tmp_path, ros_env, procs):
    from mcap.reader import make_reader
    bag = tmp_path / "mid.mcap"
    third_party_bag(bag, count=30)  # a chunk per message or two, intact summary
    with open(bag, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    data = bytearray(bag.read_bytes())
    mid = chunks[len(chunks) // 2]
    at = mid.chunk_start_offset + mid.chunk_length - 8  # inside the compressed records: the CRC fails
    data[at:at + 4] = bytes(b ^ 0xFF for b in data[at:at + 4])
    bag.write_bytes(bytes(data))
    child = procs.start("damaged", replay_cmd(bag, "--rate", "10"), env=ros_env)
    assert finish(child) == 1
    err = [line for line in child.log_tail(20).splitlines() if line.startswith("replay: ")]
    assert len(err) == 1 and "mid.mcap" in err[0] and "Traceback" not in child.log_tail(20), child.log_tail(20)
    published = int(err[0].split("published ")[1].split()[0])
    assert 0 < published < 30, err[0]


def test_the_kept_bag_plays_into_todays_types(ros_env, procs):
    """bags/default_demo.mcap, replayed over DDS, is taken by the installed (bounded, keyed) types."""
    from collabots_msgs.msg import RobotState
    from ros_probe import probe_node
    kept = HERE.parent.parent / "bags" / "default_demo.mcap"
    got: list = []
    with probe_node(ros_env, "kept_listener") as node:
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        # best effort, as the bag's publishers offered; deep, so that a loaded listener loses none to its queue
        node.create_subscription(RobotState, "/swarm/pose", got.append,
                                 QoSProfile(depth=2000, reliability=ReliabilityPolicy.BEST_EFFORT))
        child = procs.start("kept", replay_cmd(kept, "--rate", "10", "--topics", "/swarm/pose",
                                               "--wait-for-subscribers", "10"), env=ros_env)
        assert node.spin_until(lambda: len(got) >= 200, 60), (len(got), child.log_tail(5))
    assert {m.robot_id for m in got} <= set(range(12)) and all(m.header.frame_id == "world" for m in got)
    assert all(len(m.links) <= 16 for m in got)
    assert finish(child) == 0
