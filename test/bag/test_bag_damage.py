"""A sweep of damaged copies of a real bag (written here with our BagWriter): truncations anywhere,
overwritten chunks, chunk headers, message indexes, summary, footer and trailing magic, and a schema
that does not parse. For every one: `bag check` and `bag info` say it is damaged (never "intact"),
`bag recover` writes a file that our reader, `bag check` and rosbags (an independent reader) open, with
at least every message of the chunks the damage did not touch and nothing that was not in the
original, exit codes as documented, one line on stderr naming the file, no traceback."""
from __future__ import annotations

import struct

import pytest
from mcap.reader import make_reader
from mcap.writer import Writer
from rosbags.rosbag2 import Reader as RosbagsReader
from test_bag_file import known_stream, write_stream

from collabots_ros.bag import check, info, recover
from collabots_ros.bag.check import check_file, read_chunk
from collabots_ros.bag.reader import BagReader


@pytest.fixture(scope="module")
def original(tmp_path_factory):
    path = tmp_path_factory.mktemp("orig") / "orig.mcap"
    write_stream(path, known_stream(robots=3, per_kind=30), chunk_size=2048)
    data = path.read_bytes()
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    chunks = []  # (start, end, messages {(topic, log_time, data)})
    for ci in summary.chunk_indexes:
        c = read_chunk(data, ci.chunk_start_offset, len(data))
        assert c is not None and c.ok
        channels = {ch.id: ch.topic for ch in summary.channels.values()}
        chunks.append((ci.chunk_start_offset, ci.chunk_start_offset + ci.chunk_length,
                       {(channels[m.channel_id], m.log_time, m.data) for m in c.records if hasattr(m, "data")
                        and hasattr(m, "log_time")}))
    everything = set().union(*(c[2] for c in chunks))
    assert len(chunks) > 20 and len(everything) == summary.statistics.message_count
    summary_start = struct.unpack_from("<Q", data, len(data) - 8 - 20)[0]
    return data, chunks, everything, summary_start


def damaged_copies(data: bytes, chunks, summary_start: int):
    """(name, bytes, damaged byte range [lo, hi)): what a real failure does to a file."""
    n = len(data)
    out = []
    for frac in [i / 10 for i in range(1, 10)] + [0.999]:
        cut = int(n * frac)
        out.append((f"cut_{cut}", data[:cut], (cut, n)))
    for cut in (5, 8, 20, n - 1, n - 8, n - 30):
        out.append((f"cut_{cut}", data[:cut], (cut, n)))

    def overwrite(name, at, length, fill=b"\xaa"):
        bad = bytearray(data)
        bad[at:at + length] = (fill * length)[:length]
        out.append((name, bytes(bad), (at, at + length)))

    for k in range(0, len(chunks), 6):  # the middle of a chunk body: its CRC fails
        start, end, _ = chunks[k]
        overwrite(f"chunk{k}_body", (start + end) // 2, 16)
    for k in (1, len(chunks) // 2):  # a chunk's opcode and length: the walk loses its place
        overwrite(f"chunk{k}_head", chunks[k][0], 12, b"\x00")
    overwrite("message_index", chunks[2][1] + 20, 8, b"\x7f")  # the index records after chunk 2
    overwrite("summary", summary_start + 40, 4, b"\x55")
    bad = bytearray(data)  # the footer's summary CRC only
    bad[n - 12:n - 8] = struct.pack("<I", (struct.unpack_from("<I", data, n - 12)[0] + 1) % 2**32)
    out.append(("summary_crc", bytes(bad), (n - 12, n - 8)))
    overwrite("trailing_magic", n - 8, 8, b"\x00")
    return out


def intact_messages(chunks, damage, schemas_ok: bool):
    """The messages of the chunks the damage did not touch (none if no schema is left to name them)."""
    lo, hi = damage
    return set().union(*(msgs for start, end, msgs in chunks if end <= lo or start >= hi)) if schemas_ok else set()


def read_all(path):
    return {(m.topic, m.log_time, m.data) for m in BagReader(path).messages()}


def test_every_damaged_copy_is_flagged_and_salvaged(original, tmp_path, capsys):
    data, chunks, everything, summary_start = original
    copies = damaged_copies(data, chunks, summary_start)
    assert len(copies) >= 30
    seen: list[tuple] = []
    for name, blob, damage in copies:
        f = tmp_path / f"{name}.mcap"
        f.write_bytes(blob)
        magic_ok = len(blob) >= 8
        # check and info: damaged, never "intact"; one line naming the file
        rc = check.main([str(f)])
        out = capsys.readouterr()
        assert rc == (1 if magic_ok else 2), (name, rc, out)
        assert "intact" not in out.out and out.err.count("\n") == 1 and str(f) in out.err, (name, out)
        rc = info.main([str(f)])
        out = capsys.readouterr()
        assert rc == (1 if magic_ok else 2), (name, rc, out.err)
        assert out.out == "" and out.err.count("\n") == 1 and str(f) in out.err and "Traceback" not in out.err
        # recover: our reader, our check and rosbags open the output; nothing invented, nothing intact lost
        dst = tmp_path / f"{name}.rec.mcap"
        rc = recover.main([str(f), str(dst)])
        out = capsys.readouterr()
        assert "Traceback" not in out.err, (name, out.err)
        if not magic_ok:
            assert rc == 2 and str(f) in out.err, (name, out)
            continue
        # the schemas and channels are in the first chunk, and again in the summary
        schemas_ok = damage[0] >= chunks[0][1] or damage[1] <= summary_start
        expect = intact_messages(chunks, damage, schemas_ok)
        seen.append((name, len(expect)))
        if rc == 1:
            assert not expect and out.err.count("\n") == 1 and str(f) in out.err, (name, out)
            continue
        assert rc == 0, (name, out)
        got = read_all(dst)
        assert expect <= got <= everything, (name, len(expect), len(got))
        assert check_file(dst).healthy, (name, check_file(dst).problems)
        with RosbagsReader(dst) as rr:
            assert sum(1 for _ in rr.messages()) == len(got), name
        seen[-1] = (name, len(expect), len(got))
    # the sweep salvaged past damage: an overwritten early chunk still leaves most of the file
    salvaged = dict((s[0], s[-1]) for s in seen)
    assert salvaged["chunk6_body"] > len(everything) * 0.8 and salvaged["chunk1_head"] > len(everything) * 0.8
    print(f"{len(copies)} damaged copies: " + ", ".join(f"{s[0]} {s[-1]}" for s in seen))


def test_a_schema_that_does_not_parse_is_never_copied(tmp_path, capsys):
    """An unchunked file (no CRC over its schema), one byte of the schema text overwritten with 0xe9."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    from collabots_ros.bag import schema
    path = tmp_path / "plain.mcap"
    text = schema.message_definition("std_msgs/msg/String")
    with open(path, "wb") as fh:
        w = Writer(fh, use_chunking=False)
        w.start(profile="ros2", library="third-party")
        bad_id = w.register_schema("std_msgs/msg/String", "ros2msg", text.encode())
        good_id = w.register_schema("std_msgs/msg/Empty", "ros2msg", b"")
        a = w.register_channel("/bad", "cdr", bad_id, {})
        b = w.register_channel("/good", "cdr", good_id, {})
        for i in range(10):
            w.add_message(a, log_time=i, data=serialize_message(String(data=f"m{i}")), publish_time=i)
            w.add_message(b, log_time=i, data=b"\x00\x01\x00\x00\x00\x00\x00\x00", publish_time=i)
        w.finish()
    blob = bytearray(path.read_bytes())
    at = blob.index(b"string data")
    blob[at] = 0xE9  # 'string' -> '\xe9tring': neither UTF-8 nor a type
    damaged = tmp_path / "schema_e9.mcap"
    damaged.write_bytes(bytes(blob))
    assert check.main([str(damaged)]) == 1
    err = capsys.readouterr().err
    assert str(damaged) in err and "schema 'std_msgs/msg/String'" in err and "UTF-8" in err, err
    assert info.main([str(damaged)]) == 1
    assert str(damaged) in capsys.readouterr().err
    dst = tmp_path / "schema_e9.rec.mcap"
    assert recover.main([str(damaged), str(dst)]) == 0
    out = capsys.readouterr().out
    assert "left out" in out and "std_msgs/msg/String" in out, out
    r = BagReader(dst)
    assert set(r.topics) == {"/good"} and r.message_count == 10
    assert check_file(dst).healthy
