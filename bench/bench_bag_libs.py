"""The bag package against the libraries that do the same jobs, side by side in one run.

Offline (no DDS): write N messages of the swarm's own types (collabots_msgs/RobotState on /swarm/pose,
nav_msgs/Odometry, sensor_msgs/LaserScan, 12 robots) with
  ours     collabots_ros.bag.writer.BagWriter (mcap's Writer plus rosbag2's conventions),
  mcap     mcap.writer.Writer alone, same chunk size, zstd, schemas and channel metadata,
  rosbags  rosbags.rosbag2.Writer, MCAP storage, zstd (StoragePlugin.MCAP, CompressionMode.STORAGE);
msgs/s, MB/s of payload, file size. Then read our file back with BagReader, mcap's SeekingReader
(validate_crcs=True, log-time order) and rosbags.rosbag2.Reader; msgs/s.
Live: the recorder node (collabots_ros.nodes.recorder) with each writer backend recording
test/bag/bag_publisher.py (12 robots x 35 Hz x rate factor, reliable): messages lost, recorder CPU s.
Medians of --repeats runs; ratios are other/ours (> 1: the library is faster).

    python -m bench.bench_bag_libs [--messages 20000] [--repeats 3] [--live-duration 5]
                                   [--rate-scale 8] [--write docs/_bench_bag_libs.md]
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import signal
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from bench.common import commit, emit, load_average, machine, median

ROOT = Path(__file__).resolve().parent.parent
PUBLISHER = ROOT / "test" / "bag" / "bag_publisher.py"
CHUNK = 768 * 1024
TYPES = (("/swarm/pose", "collabots_msgs/msg/RobotState"), ("odom", "nav_msgs/msg/Odometry"),
         ("proximity", "sensor_msgs/msg/LaserScan"))


# -- the messages ----------------------------------------------------------------------------------------
def swarm_messages(n: int, robots: int = 12) -> list[tuple[str, str, bytes, int]]:
    """(topic, type, CDR bytes, log time) for n messages cycling over robots and the three streams."""
    from collabots_msgs.msg import RobotState
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import LaserScan
    out, t0 = [], 1_800_000_000_000_000_000
    for i in range(n):
        robot, kind, k = i % robots, (i // robots) % 3, i // (3 * robots)
        if kind == 0:
            m = RobotState(robot_id=robot, x=robot + k * 0.01, y=-k * 0.02, layer=k % 6, links=[robot, k])
            m.header.stamp.sec, m.header.frame_id = k, "world"
            topic = TYPES[0][0]
        elif kind == 1:
            m = Odometry()
            m.header.frame_id, m.child_frame_id = "world", f"robot_{robot}"
            m.pose.pose.position.x, m.twist.twist.linear.x = k * 0.05, 0.1
            topic = f"/robot_{robot}/odom"
        else:
            m = LaserScan(angle_min=-3.14, angle_max=3.14, range_max=2.0, ranges=[float(robot), float(k)] * 4)
            topic = f"/robot_{robot}/proximity"
        out.append((topic, TYPES[kind][1], serialize_message(m), t0 + i * 1_000_000))
    return out


def _topics(msgs) -> dict[str, str]:
    return {topic: type_name for topic, type_name, _d, _t in msgs}


# -- writer backends: the recorder's interface (add_topic, write, flush, close, message_count, topics) ---
class McapBackend:
    """mcap's Writer alone with our chunking, compression, schemas and channel metadata: no bag
    directory, no splitting, no per-file statistics, no rosbag2 metadata record."""

    def __init__(self, path, *, compression: str = "zstd", chunk_size: int = CHUNK, **_ignored):
        from mcap.writer import Writer
        from collabots_ros.bag.writer import COMPRESSIONS, PROFILE
        self._f = open(path, "wb")
        self._w = Writer(self._f, chunk_size=chunk_size, compression=COMPRESSIONS[compression])
        self._w.start(profile=PROFILE, library="bench")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.topics: dict[str, str] = {}
        self.message_count = 0

    def add_topic(self, name, type_name, offered=(), *, type_hash=None):
        from collabots_ros.bag import qos as bag_qos, schema as bag_schema
        if name in self._channels:
            return
        if type_name not in self._schemas:
            self._schemas[type_name] = self._w.register_schema(
                type_name, bag_schema.SCHEMA_ENCODING, bag_schema.message_definition(type_name).encode())
        self._channels[name] = self._w.register_channel(
            name, bag_schema.MESSAGE_ENCODING, self._schemas[type_name],
            {"offered_qos_profiles": bag_qos.dump_profiles(list(offered)),
             "topic_type_hash": type_hash or bag_schema.type_hash(type_name)})
        self.topics[name] = type_name

    def write(self, topic, data, log_time, publish_time=None, sequence=0):
        self._w.add_message(self._channels[topic], log_time=log_time, data=data,
                            publish_time=log_time if publish_time is None else publish_time,
                            sequence=sequence & 0xFFFFFFFF)
        self.message_count += 1

    def flush(self):
        self._w.flush()

    def close(self):
        if self._f.closed:
            return
        self._w.finish()
        self._f.close()


class RosbagsBackend:
    """rosbags' rosbag2 Writer, MCAP storage, zstd chunks. It writes a bag directory only, one time per
    message (log = publish, no sequence), no topic_type_hash channel metadata, chunk CRC 0, a chunk
    only when 1 MiB is full: flush() reaches into its storage object to close the chunk early."""

    def __init__(self, path, *, compression: str = "zstd", **_ignored):
        from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
        path = Path(path)
        if path.suffix == ".mcap":
            path = path.with_suffix("")
        self._w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        if compression != "none":
            self._w.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self._w.open()
        self._conns: dict[str, Any] = {}
        self.topics: dict[str, str] = {}
        self.message_count = 0
        self._open = True

    def add_topic(self, name, type_name, offered=(), *, type_hash=None):
        from rosbags.rosbag2.metadata import parse_qos
        from collabots_ros.bag import schema as bag_schema
        if name in self._conns:
            return
        qos = parse_qos([dict(p) for p in offered]) if offered else []
        self._conns[name] = self._w.add_connection(
            name, type_name, msgdef=bag_schema.message_definition(type_name),
            rihs01=type_hash or bag_schema.type_hash(type_name), offered_qos_profiles=qos)
        self.topics[name] = type_name

    def write(self, topic, data, log_time, publish_time=None, sequence=0):
        self._w.write(self._conns[topic], log_time, data)
        self.message_count += 1

    def flush(self):
        storage = self._w.storage
        if storage is not None and storage.chunk.bio.tell():
            storage.close_chunk()
            storage.bio.flush()

    def close(self):
        if self._open:
            self._w.close()
            self._open = False


def _ours(path, **kw):
    from collabots_ros.bag.writer import BagWriter
    return BagWriter(path, **kw)


BACKENDS = {"ours": _ours, "mcap": McapBackend, "rosbags": RosbagsBackend}


def _file_of(path: Path) -> Path:
    """The .mcap a backend wrote for `path` (rosbags writes <dir>/<dir>.mcap)."""
    if path.exists() and path.is_file():
        return path
    d = path.with_suffix("") if path.suffix == ".mcap" else path
    return next(d.glob("*.mcap"))


# -- offline ---------------------------------------------------------------------------------------------
def write_once(backend: str, path: Path, msgs) -> tuple[float, float]:
    """(seconds for the whole file, seconds for the write calls alone)."""
    topics = _topics(msgs)
    from collabots_ros.bag import qos as bag_qos
    offered = [bag_qos.default_profile()]
    t = time.perf_counter()
    w = BACKENDS[backend](path, compression="zstd", chunk_size=CHUNK)
    for name, type_name in topics.items():
        w.add_topic(name, type_name, offered)
    t_loop = time.perf_counter()
    for topic, _type, data, log_time in msgs:
        w.write(topic, data, log_time, log_time)
    loop = time.perf_counter() - t_loop
    w.close()
    return time.perf_counter() - t, loop


def read_once(reader: str, path: Path) -> tuple[float, int]:
    t, n = time.perf_counter(), 0
    if reader in ("ours", "ours_plain"):  # ours_plain: the plain read, rosbags' Reader under BagReader
        from collabots_ros.bag.reader import BagReader
        for m in BagReader(path).messages(publish_times=reader == "ours"):
            n += len(m.data) > 0
    elif reader == "mcap":
        from mcap.reader import make_reader
        with open(path, "rb") as f:
            for _s, _c, m in make_reader(f, validate_crcs=True).iter_messages(log_time_order=True):
                n += len(m.data) > 0
    else:
        from rosbags.rosbag2 import Reader
        with Reader(path) as r:
            for _c, _t, raw in r.messages():
                n += len(raw) > 0
    return time.perf_counter() - t, n


def offline(n: int, repeats: int, tmp: Path) -> dict[str, Any]:
    msgs = swarm_messages(n)
    payload = sum(len(d) for _t, _y, d, _l in msgs)
    res: dict[str, Any] = {"n": n, "payload": payload, "write": {}, "read": {}}
    whole: dict[str, list[float]] = {b: [] for b in BACKENDS}
    loops: dict[str, list[float]] = {b: [] for b in BACKENDS}
    reads: dict[str, list[float]] = {r: [] for r in ("ours", "ours_plain", "mcap", "rosbags")}
    for i in range(repeats):  # interleaved: a change of load hits every backend alike
        for backend in BACKENDS:
            w, loop = write_once(backend, tmp / f"w_{backend}_{i}.mcap", msgs)
            whole[backend].append(w)
            loops[backend].append(loop)
        for reader in reads:
            s, got = read_once(reader, tmp / "w_ours_0.mcap")
            if got != n:
                raise SystemExit(f"{reader} reader read {got} of {n} messages")
            reads[reader].append(s)
    for backend in BACKENDS:
        res["write"][backend] = {"s": median(whole[backend]), "loop": median(loops[backend]),
                                 "size": _file_of(tmp / f"w_{backend}_0.mcap").stat().st_size}
    res["read"] = {r: {"s": median(v)} for r, v in reads.items()}
    return res


# -- live ------------------------------------------------------------------------------------------------
def recorder_child(backend: str, argv: list[str]) -> int:
    """Run the recorder node with `backend` as its writer; print its CPU seconds as JSON at the end."""
    from collabots_ros.nodes import recorder
    if backend != "ours":
        recorder.BagWriter = BACKENDS[backend]
    rc = recorder.main(["record", *argv])  # argv[0] is the program's name, as in sys.argv
    ru = resource.getrusage(resource.RUSAGE_SELF)
    print(json.dumps({"cpu": ru.ru_utime + ru.ru_stime}), flush=True)
    return rc


def count_recorded(path: Path) -> dict[str, int]:
    from rosbags.rosbag2 import Reader  # one independent reader for every backend's file
    counts: dict[str, int] = {}
    with Reader(_file_of(path)) as r:
        for c, _t, _raw in r.messages():
            counts[c.topic] = counts.get(c.topic, 0) + 1
    return counts


def _json_line(child, prefix: str, what: str) -> dict:
    lines = [ln for ln in child.log_tail(8).splitlines() if ln.startswith(prefix)]
    if not lines:
        raise SystemExit(f"{what} printed no result; its log ends:\n{child.log_tail(15)}")
    return json.loads(lines[-1])


def live_once(backend: str, env: dict, tmp: Path, tag: str, duration: float, scale: float,
              robots: int) -> dict[str, float]:
    from collabots_ros.processes import ProcessGroup
    out = tmp / f"live_{tag}.mcap"
    group = ProcessGroup(log_dir=tmp / f"logs_{tag}")
    try:
        rec = group.start("record", [sys.executable, "-m", "bench.bench_bag_libs", "--recorder-child", backend,
                                     "--", "-o", str(out)], env=env)
        pub = group.start("publisher", [sys.executable, str(PUBLISHER), "--robots", str(robots), "--duration",
                                        str(duration), "--rate-scale", str(scale), "--match-timeout", "120"],
                          env=env)
        pub.proc.wait(timeout=180 + duration)
        if pub.proc.returncode:
            raise SystemExit(f"publisher failed: {pub.log_tail(3)}\nrecorder ({backend}): {rec.log_tail(10)}")
        sent = _json_line(pub, "{", "publisher")
        os.killpg(rec.pid, signal.SIGINT)
        rec.proc.wait(timeout=60)
        cpu = _json_line(rec, '{"cpu"', f"recorder ({backend})")["cpu"]
    finally:
        group.stop_all()
    got = count_recorded(out)
    n_sent = sum(sent.values())
    return {"sent": n_sent, "lost": sum(max(0, sent[t] - got.get(t, 0)) for t in sent), "cpu": cpu}


def live(repeats: int, duration: float, scale: float, robots: int, tmp: Path) -> dict[str, dict[str, float]]:
    from collabots_ros.processes import DomainLease, isolated_env
    runs: dict[str, list[dict[str, float]]] = {b: [] for b in BACKENDS}
    with DomainLease() as lease:
        env = isolated_env(lease.domain_id)
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
        for i in range(repeats):  # interleaved: a change of load hits every backend alike
            for backend in BACKENDS:
                runs[backend].append(live_once(backend, env, tmp, f"{backend}_{i}", duration, scale, robots))
    return {b: {k: median(r[k] for r in rs) for k in ("sent", "lost", "cpu")} for b, rs in runs.items()}


# -- report ----------------------------------------------------------------------------------------------
def report(args, off: dict[str, Any], liv: dict[str, dict[str, float]] | None, load0: float) -> list[str]:
    n, mb = off["n"], off["payload"] / 1e6
    w, r = off["write"], off["read"]
    lines = [
        "## Bag code against the libraries (python -m bench.bench_bag_libs)",
        "",
        f"Machine: {machine()}. Commit {commit()}. Load average {load0:.2f} at the start, "
        f"{load_average():.2f} at the end. Medians of {args.repeats} runs.",
        "",
        f"Offline: {n} messages of the swarm's types (RobotState, Odometry, LaserScan; 12 robots), "
        f"{mb:.2f} MB of CDR payload, zstd, 768 KiB chunks (rosbags: its fixed 1 MiB).",
        "",
        "| writer | msgs/s | MB/s | speed vs ours | write calls alone msgs/s | vs ours | file size |",
        "|---|---|---|---|---|---|---|",
        *[f"| {b} | {n / v['s']:.0f} | {mb / v['s']:.1f} | {w['ours']['s'] / v['s']:.2f} | "
          f"{n / v['loop']:.0f} | {w['ours']['loop'] / v['loop']:.2f} | {v['size'] / 1024:.0f} KiB |"
          for b, v in w.items()],
        "",
        "msgs/s: the whole file (open, topics, messages, close; ours also writes the rosbag2 metadata "
        "record and fsyncs); write calls alone: the per-message cost.",
        "",
        "| reader (our file) | msgs/s | speed vs ours |",
        "|---|---|---|",
        *[f"| {b} | {n / v['s']:.0f} | {r['ours']['s'] / v['s']:.2f} |" for b, v in r.items()],
        "",
        "Every reader checks chunk CRCs as it reads (mcap: validate_crcs=True); ours also checks the "
        "trailing magic and the summary CRC at open. ours_plain: `BagReader.messages(publish_times=False)`, "
        "the plain read (replay, render): our open and checks, then rosbags' Reader per file.",
        "",
    ]
    if liv:
        lines += [
            f"Live: the recorder node with each writer, recording {args.robots} robots x 35 Hz x "
            f"{args.rate_scale:g} for {args.live_duration:g} s (one publisher process, reliable), "
            f"runs interleaved.",
            "",
            "| recorder writer | sent | lost | recorder CPU s | CPU vs ours |",
            "|---|---|---|---|---|",
            *[f"| {b} | {v['sent']:.0f} | {v['lost']:.0f} | {v['cpu']:.2f} | "
              f"{v['cpu'] / liv['ours']['cpu']:.2f} |" for b, v in liv.items()],
            "",
        ]
    return lines


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--recorder-child"]:
        rest = argv[2:]
        return recorder_child(argv[1], rest[1:] if rest[:1] == ["--"] else rest)
    ap = argparse.ArgumentParser(prog="python -m bench.bench_bag_libs", description=__doc__.split("\n")[0])
    ap.add_argument("--messages", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--live-duration", type=float, default=5.0, help="seconds of publishing per live run")
    ap.add_argument("--rate-scale", type=float, default=8.0, help="publisher rate factor over 12 x 35 Hz")
    ap.add_argument("--robots", type=int, default=12)
    ap.add_argument("--no-live", action="store_true", help="offline figures only")
    ap.add_argument("--write", default=None, metavar="MD", help="also write the table here")
    args = ap.parse_args(argv)
    if args.repeats < 1 or args.messages < 1:
        ap.error("--repeats and --messages must be >= 1")
    load0 = load_average()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        off = offline(args.messages, args.repeats, tmp)
        liv = None if args.no_live else live(args.repeats, args.live_duration, args.rate_scale, args.robots, tmp)
    emit(report(args, off, liv, load0), args.write)
    return 0


if __name__ == "__main__":
    sys.exit(main())
