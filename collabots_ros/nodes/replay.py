"""The `replay` executable: publish a bag's messages with their original timing.

replay BAG [BAG ...] [--rate R] [--start-offset S] [--loop] [--topics T ...] [--exclude T ...]
       [--remap FROM:=TO ...] [--clock HZ] [--delay S] [--wait-for-subscribers S] [--recover]
Any rosbag2-style MCAP with cdr messages whose types are installed plays; QoS per topic from the
recorded offered_qos_profiles (rosbag2's adapt_offer_to_recorded_offers). Ctrl-C stops cleanly (exit 0).
A bag that cannot be played: one line, exit 1; one that turns out damaged part-way (a chunk failing its
CRC) stops there with one line saying how many messages were published before it, exit 1.
"""
from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass, field

import rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from collabots_ros.bag import BagError
from collabots_ros.bag import qos as bag_qos
from collabots_ros.bag.reader import BagReader, Topic
from collabots_ros.bag.schema import import_message_type
from collabots_ros.bag.topics import Remap, TopicFilter
from collabots_ros.nodes.recorder import command_line, qos_from_dict

QUEUE_DEPTH = 100  # rosbag2 offers keep_last 10; deeper so a burst of a reliable topic is not overwritten
_SLICE = 0.05  # longest uninterrupted sleep [s]: bounds the reaction to Ctrl-C and the /clock jitter


@dataclass
class PlayStats:
    published: int = 0
    lateness_ns: list[int] = field(default_factory=list)  # wall publish time - scheduled time

    def percentile(self, q: float) -> float:
        if not self.lateness_ns:
            return 0.0
        xs = sorted(self.lateness_ns)
        return xs[min(len(xs) - 1, int(q / 100.0 * len(xs)))] / 1e6


def check_types(topics: list[Topic]) -> dict[str, type]:
    """Message classes per topic; one BagError naming every missing or unplayable type."""
    classes, missing, bad = {}, [], []
    for t in topics:
        if t.serialization_format != "cdr":
            bad.append(f"{t.name} ({t.serialization_format})")
            continue
        try:
            classes[t.name] = import_message_type(t.type)
        except BagError:  # MissingTypeError, or a type name that does not parse
            missing.append(f"{t.type or '<no schema>'} ({t.name})")
    if bad:
        raise BagError(f"only cdr messages can be played; not: {', '.join(bad)}")
    if missing:
        raise BagError(f"message types not installed: {', '.join(sorted(missing))}")
    return classes


class Player(Node):
    """Publishers for the bag's topics (remapped), and the timing loop that feeds them."""

    def __init__(self, reader: BagReader, topics: list[Topic], classes: dict[str, type], remap: Remap,
                 clock_hz: float = 0.0):
        super().__init__("collabots_replay")
        self.reader, self.remap = reader, remap
        self.publishers_by_topic = {}
        for t in topics:
            qos = qos_from_dict(bag_qos.adapt_offer(t.offered_qos_profiles, depth=QUEUE_DEPTH))
            self.publishers_by_topic[t.name] = self.create_publisher(classes[t.name], remap.apply(t.name), qos)
        self.clock_pub = None
        if clock_hz > 0:
            from rosgraph_msgs.msg import Clock
            self._clock_cls = Clock
            self.clock_pub = self.create_publisher(Clock, "/clock", 10)
        self.clock_period = 1.0 / clock_hz if clock_hz > 0 else 0.0
        self._next_progress: float | None = None  # kept across loops, so short bags report too

    def wait_for_subscribers(self, timeout: float, stop: list[int]) -> bool:
        end = time.monotonic() + timeout
        pubs = list(self.publishers_by_topic.values())
        while time.monotonic() < end and not stop:
            if all(p.get_subscription_count() > 0 for p in pubs):
                return True
            time.sleep(_SLICE)
        return False

    def publish_clock(self, bag_ns: int) -> None:
        msg = self._clock_cls()
        msg.clock.sec, msg.clock.nanosec = divmod(int(bag_ns), 1_000_000_000)
        self.clock_pub.publish(msg)

    def play_once(self, start_ns: int, rate: float, stop: list[int], stats: PlayStats,
                  progress_period: float) -> None:
        """One pass: message at log time t goes out at wall t0 + (t - start_ns) / rate."""
        t0 = time.monotonic_ns()
        end_ns = self.reader.end_time
        next_clock = 0.0
        if self._next_progress is None:
            self._next_progress = time.monotonic() + progress_period
        topics = list(self.publishers_by_topic)

        def bag_now() -> int:
            return start_ns + int((time.monotonic_ns() - t0) * rate)

        for m in self.reader.messages(topics=topics, start_time=start_ns, publish_times=False):
            due = t0 + int((m.log_time - start_ns) / rate)
            while not stop:
                now = time.monotonic_ns()
                if self.clock_pub is not None and time.monotonic() >= next_clock:
                    self.publish_clock(bag_now())
                    next_clock = time.monotonic() + self.clock_period
                if progress_period and time.monotonic() >= self._next_progress:
                    span = max(1, end_ns - self.reader.start_time)
                    pos = min(bag_now(), end_ns) - self.reader.start_time
                    print(f"[replay] bag time {pos / 1e9:8.3f} / {span / 1e9:.3f} s ({100.0 * pos / span:5.1f} %)"
                          f"  {stats.published} msgs  rate {rate:g}x", flush=True)
                    self._next_progress = time.monotonic() + progress_period
                wait = (due - now) / 1e9
                if wait <= 0:
                    break
                limit = min(wait, _SLICE)
                if self.clock_pub is not None:
                    limit = min(limit, max(0.0, next_clock - time.monotonic()))
                time.sleep(limit)
            if stop:
                return
            self.publishers_by_topic[m.topic].publish(m.data)
            stats.lateness_ns.append(time.monotonic_ns() - due)
            stats.published += 1


def parse_args(argv: list[str]) -> argparse.Namespace:
    from collabots_ros.arguments import VerbParser  # a bad argument: one line, exit 2
    parser = VerbParser(prog="replay", description="Play an MCAP bag (rosbag2 conventions) "
                                     "with its original timing.")
    parser.add_argument("bag", nargs="+", help="a .mcap file, a rosbag2 bag directory, or several .mcap files")
    parser.add_argument("-r", "--rate", type=float, default=1.0, help="rate factor (2 = twice as fast)")
    parser.add_argument("--start-offset", type=float, default=0.0, metavar="S",
                        help="skip the first S seconds of the bag")
    parser.add_argument("-l", "--loop", action="store_true", help="play again from the start offset when done")
    parser.add_argument("--topics", nargs="+", action="extend", default=[], metavar="T", help="topics or patterns to play (default all)")
    parser.add_argument("--exclude", nargs="+", action="extend", default=[], metavar="T", help="topics or patterns not to play")
    parser.add_argument("--remap", nargs="+", action="extend", default=[], metavar="FROM:=TO",
                        help="rename a topic, or every topic under a namespace")
    parser.add_argument("--clock", type=float, default=0.0, metavar="HZ",
                        help="publish /clock from the bag's time at HZ (replaces a recorded /clock)")
    parser.add_argument("-d", "--delay", type=float, default=0.0, metavar="S", help="wait S seconds before playing")
    parser.add_argument("--wait-for-subscribers", type=float, default=0.0, metavar="S",
                        help="wait up to S seconds until every topic has a subscriber")
    parser.add_argument("--recover", action="store_true", help="play the complete chunks of a damaged file")
    parser.add_argument("--progress-period", type=float, default=1.0, metavar="S", help="0 = no progress lines")
    args = parser.parse_args(argv)
    if args.rate <= 0:
        parser.error("--rate must be > 0")
    for key in ("start_offset", "clock", "delay", "wait_for_subscribers", "progress_period"):
        if getattr(args, key) < 0:
            parser.error(f"--{key.replace('_', '-')} must be >= 0")
    return args


def main(argv: list[str] | None = None) -> int:
    args, ros_argv, stop = command_line(argv, parse_args)
    try:
        reader = BagReader(args.bag[0] if len(args.bag) == 1 else args.bag, recover=args.recover)
        exclude = tuple(args.exclude) + (("/clock",) if args.clock > 0 else ())
        selection = TopicFilter(include=tuple(args.topics), exclude=exclude)
        remap = Remap.parse(args.remap)
        topics = [t for t in reader.topics.values() if selection.matches(t.name) and t.message_count]
        if not topics:
            raise BagError("no messages to play on the selected topics")
        classes = check_types(topics)
    except (BagError, ValueError, OSError) as exc:
        print(f"replay: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:  # noqa: BLE001 - a user gets one line, never a traceback
        print(f"replay: {args.bag[0]}: unreadable ({type(exc).__name__}: {exc})", file=sys.stderr)
        return 2
    from collabots_ros.nodes.shutdown import ros_init
    if (err := ros_init("replay", args=ros_argv, signal_handler_options=SignalHandlerOptions.NO)) is not None:
        print(err, file=sys.stderr)
        return 2
    node = Player(reader, topics, classes, remap, clock_hz=args.clock)
    stats = PlayStats()
    start_ns = reader.start_time + int(args.start_offset * 1e9)
    try:
        if args.wait_for_subscribers and not node.wait_for_subscribers(args.wait_for_subscribers, stop):
            print("[replay] not every topic has a subscriber; playing anyway", flush=True)
        end = time.monotonic() + args.delay
        while time.monotonic() < end and not stop:
            time.sleep(_SLICE)
        print(f"[replay] playing {len(topics)} topics from {', '.join(str(f.path) for f in reader.files)}",
              flush=True)
        while not stop:
            node.play_once(start_ns, args.rate, stop, stats, args.progress_period)
            if not args.loop:
                break
        time.sleep(0.2)  # reliable publishers: let the last samples reach their readers
        print(f"[replay] published {stats.published} messages; lateness p50 {stats.percentile(50):.3f} ms, "
              f"p99 {stats.percentile(99):.3f} ms{' (stopped)' if stop else ''}", flush=True)
    except BagError as exc:
        print(f"replay: {exc}; published {stats.published} messages before that", file=sys.stderr)
        return 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
