"""The `record` executable: subscribe raw to the swarm's topics (new robots' as they appear) and write
them to MCAP in rosbag2's conventions.

record [-o PATH] [--topics T ...] [--all] [--exclude T ...] [--compression zstd|lz4|none]
       [--split-size MB] [--split-duration S] [--duration S] [--ros-args ...]
SIGINT / SIGTERM: stop discovering, take every message still queued, finalize the file, exit 0.
"""
from __future__ import annotations

import argparse
import signal
import sys
import time
from datetime import datetime
from typing import Any

import rclpy
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)
from rclpy.signals import SignalHandlerOptions

from collabots_ros.bag import qos as bag_qos
from collabots_ros.bag.schema import MissingTypeError, import_message_type, type_hash
from collabots_ros.bag.topics import TopicFilter
from collabots_ros.bag.writer import BagWriter

_POLICY_ENUMS = {"history": HistoryPolicy, "reliability": ReliabilityPolicy,
                 "durability": DurabilityPolicy, "liveliness": LivelinessPolicy}


def qos_to_dict(profile: QoSProfile) -> dict[str, Any]:
    """A publisher's QoS as rosbag2 records it (offered_qos_profiles entry)."""
    d: dict[str, Any] = {}
    for key in bag_qos.KEYS:
        value = getattr(profile, key)
        if key in _POLICY_ENUMS:
            d[key] = value.name.lower()
        elif key in bag_qos.DURATIONS:
            d[key] = bag_qos.duration_from_ns(value.nanoseconds)
        elif key == "depth":
            d[key] = int(value)
        else:
            d[key] = bool(value)
    return d


def qos_from_dict(d: dict[str, Any]) -> QoSProfile:
    """A recorded profile back into rclpy ('unknown' policies become system_default)."""
    kwargs: dict[str, Any] = {}
    for key, enum in _POLICY_ENUMS.items():
        name = str(d[key]).upper()
        kwargs[key] = enum[name] if name in enum.__members__ else enum.SYSTEM_DEFAULT
    for key in bag_qos.DURATIONS:
        kwargs[key] = Duration(nanoseconds=int(d[key]["sec"]) * 1_000_000_000 + int(d[key]["nsec"]))
    depth = int(d["depth"])
    if kwargs["history"] == HistoryPolicy.KEEP_LAST and depth <= 0:
        depth = 10  # keep_last needs a depth; rosbag2's default
    return QoSProfile(depth=depth, avoid_ros_namespace_conventions=bool(d["avoid_ros_namespace_conventions"]),
                      **kwargs)


def split_ros_args(argv: list[str]) -> tuple[list[str], list[str]]:
    """(our arguments, argv for rclpy.init): only --ros-args ... [--] sections go to rcl, so that our
    own FROM:=TO remap arguments are not taken for rcl's deprecated remap syntax."""
    ours, ros, in_ros = [], [argv[0] if argv else "node"], False
    for a in argv[1:]:
        if a == "--ros-args":
            in_ros = True
            ros.append(a)
        elif in_ros and a == "--":
            in_ros = False
        elif in_ros:
            ros.append(a)
        else:
            ours.append(a)
    return ours, ros


def command_line(argv: list[str] | None, parse_args) -> tuple[argparse.Namespace, list[str], list[int]]:
    """(our parsed arguments, argv for rclpy.init, stop): SIGINT/SIGTERM append to stop instead of raising,
    so a recording or a replay ends between two messages, its file complete."""
    ours, ros_argv = split_ros_args(list(sys.argv if argv is None else argv))
    args = parse_args(ours)
    stop: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: stop.append(signum))
    return args, ros_argv, stop


class Recorder(Node):
    """Discovers matching topics periodically and writes every raw message it receives."""

    def __init__(self, writer: BagWriter, selection: TopicFilter, depth: int = 1000,
                 discovery_period: float = 0.5, chunk_interval: float = 1.0):
        super().__init__("collabots_recorder")
        self.writer, self.selection, self.depth = writer, selection, depth
        self.received = 0
        self._subs: dict[str, Any] = {}
        self._skipped: set[str] = set()
        self.discovering = True
        self.create_timer(discovery_period, self.discover)
        # a complete chunk every chunk_interval: a hard kill loses at most that much
        self.create_timer(chunk_interval, writer.flush)
        self.discover()

    def discover(self) -> None:
        if not self.discovering:
            return
        for name, types in self.get_topic_names_and_types():
            if name in self._subs or name in self._skipped or not self.selection.matches(name):
                continue
            publishers = self.get_publishers_info_by_topic(name)
            if not publishers:
                continue  # no publisher yet: its QoS decides ours, so wait for one
            self._subscribe(name, types, publishers)

    def _subscribe(self, name: str, types: list[str], publishers: list) -> None:
        type_name = types[0]
        if len(types) > 1:
            self.get_logger().warning(f"{name} has several types {types}; recording {type_name}")
        try:
            msg_type = import_message_type(type_name)
            offered = [qos_to_dict(p.qos_profile) for p in publishers]
            digest = type_hash(type_name) or str(getattr(publishers[0], "topic_type_hash", "") or "")
            self.writer.add_topic(name, type_name, offered, type_hash=digest)
        except (MissingTypeError, ValueError) as exc:
            self.get_logger().warning(f"not recording {name}: {exc}")
            self._skipped.add(name)
            return
        request = qos_from_dict(bag_qos.adapt_request(offered, self.depth))
        self._subs[name] = self.create_subscription(
            msg_type, name, lambda data, info, topic=name: self._on_message(topic, data, info),
            request, raw=True)
        self.get_logger().info(f"recording {name} [{type_name}] from {len(publishers)} publisher(s), "
                               f"{request.reliability.name.lower()}")

    def _on_message(self, topic: str, data: bytes, info: dict) -> None:
        log_time = info.get("received_timestamp") or time.time_ns()
        self.writer.write(topic, data, log_time=log_time, publish_time=info.get("source_timestamp") or log_time,
                          sequence=info.get("publication_sequence_number") or 0)
        self.received += 1


def parse_args(argv: list[str]) -> argparse.Namespace:
    from collabots_ros.arguments import VerbParser  # a bad argument: one line, exit 2
    parser = VerbParser(prog="record", description="Record the swarm's topics to MCAP "
                                     "(rosbag2 conventions). Ctrl-C finalizes the file.")
    parser.add_argument("-o", "--output", default=None,
                        help="a .mcap file, or a bag directory (default: rosbag2_YYYY_MM_DD-HH_MM_SS)")
    parser.add_argument("--topics", nargs="+", action="extend", default=None, metavar="T",
                        help="topics or glob patterns to record (default: the swarm's topics)")
    parser.add_argument("--all", action="store_true", help="record every topic in the graph")
    parser.add_argument("--exclude", nargs="+", action="extend", default=[], metavar="T", help="topics or patterns to leave out")
    parser.add_argument("--compression", choices=["zstd", "lz4", "none"], default="zstd")
    parser.add_argument("--split-size", type=float, default=0.0, metavar="MB",
                        help="start a new file after this many MB (bag directory only)")
    parser.add_argument("--split-duration", type=float, default=0.0, metavar="S",
                        help="start a new file after this many seconds of messages (bag directory only)")
    parser.add_argument("--duration", type=float, default=0.0, metavar="S", help="stop after S seconds")
    parser.add_argument("--chunk-size", type=int, default=768 * 1024, metavar="BYTES")
    parser.add_argument("--chunk-interval", type=float, default=1.0, metavar="S",
                        help="close a chunk at least this often (bounds the loss if killed hard)")
    parser.add_argument("--discovery-period", type=float, default=0.5, metavar="S")
    parser.add_argument("--depth", type=int, default=1000, help="subscription queue depth (keep_last)")
    args = parser.parse_args(argv)
    for key in ("split_size", "split_duration", "duration", "discovery_period", "chunk_interval"):
        if getattr(args, key) < 0 or (key in ("discovery_period", "chunk_interval") and getattr(args, key) == 0):
            parser.error(f"--{key.replace('_', '-')} must be {'> 0' if 'period' in key or 'interval' in key else '>= 0'}")
    if args.depth < 1:
        parser.error("--depth must be >= 1")
    if args.all and args.topics:
        parser.error("--all and --topics exclude each other")
    return args


def main(argv: list[str] | None = None) -> int:
    args, ros_argv, stop = command_line(argv, parse_args)
    output = args.output or datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
    try:
        selection = TopicFilter(include=() if args.all else tuple(args.topics or TopicFilter().include),
                                exclude=tuple(args.exclude))
        writer = BagWriter(output, compression=args.compression, chunk_size=args.chunk_size,
                           split_size=int(args.split_size * 1e6), split_duration=args.split_duration)
    except (ValueError, OSError) as exc:
        print(f"record: {exc}", file=sys.stderr)
        return 2
    from collabots_ros.nodes.shutdown import ros_init
    if (err := ros_init("record", args=ros_argv, signal_handler_options=SignalHandlerOptions.NO)) is not None:
        writer.close()
        print(err, file=sys.stderr)
        return 2
    node = Recorder(writer, selection, depth=args.depth, discovery_period=args.discovery_period,
                    chunk_interval=args.chunk_interval)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    started = time.monotonic()
    print(f"recording to {output}", flush=True)
    try:
        while not stop and rclpy.ok() and (not args.duration or time.monotonic() - started < args.duration):
            executor.spin_once(timeout_sec=0.1)
        # take what is already queued or in flight: quiet for 0.3 s, or 3 s at most
        node.discovering = False
        quiet, deadline = time.monotonic(), time.monotonic() + 3.0
        while time.monotonic() - quiet < 0.3 and time.monotonic() < deadline and rclpy.ok():
            before = node.received
            executor.spin_once(timeout_sec=0.05)
            if node.received != before:
                quiet = time.monotonic()
    finally:
        writer.close()
        print(f"recorded {writer.message_count} messages on {len(writer.topics)} topics to {output}", flush=True)
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
