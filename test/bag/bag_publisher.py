"""Peer process for the bag tests: robots publishing a known, deterministic stream.

`bag_publisher.py --robots 12 --duration 3 [--prefix /robot_]` publishes, per robot, /swarm/pose
(RobotState, 5 Hz, one shared topic), <ns>/odom (Odometry, 20 Hz) and <ns>/proximity (LaserScan, 10 Hz),
reliable, after every publisher has matched a subscriber. Message k of a stream is make(topic, robot, k),
so a test can rebuild every message; each is serialized once and published raw, and with --dump FILE
the exact bytes sent are appended there (rclpy leaves CDR alignment padding uninitialized, so
serializing the same message again need not give the same bytes). Prints {topic: count} as JSON.
"""
from __future__ import annotations

import argparse
import json
import sys
import time

import rclpy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from sensor_msgs.msg import LaserScan

from collabots_msgs.msg import RobotState

STREAMS = (("pose", 5.0), ("odom", 20.0), ("proximity", 10.0))
QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def topic_of(kind: str, robot: int, prefix: str = "/robot_") -> str:
    return "/swarm/pose" if kind == "pose" else f"{prefix}{robot}/{kind}"


def make(kind: str, robot: int, k: int):
    """The k-th message of one robot's stream: every field a function of (robot, k)."""
    if kind == "pose":
        m = RobotState(robot_id=robot, x=robot + k * 0.01, y=-k * 0.02, layer=k % 6, links=[robot, k])
        m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id = k, robot, "world"
        return m
    if kind == "odom":
        m = Odometry()
        m.header.stamp.sec, m.header.frame_id, m.child_frame_id = k, "odom", f"robot_{robot}"
        m.pose.pose.position.x, m.twist.twist.angular.z = k * 0.05, robot * 0.1
        return m
    if kind == "proximity":
        m = LaserScan(angle_min=-1.0, angle_max=1.0, range_max=2.0, ranges=[float(robot), float(k)] * 4)
        m.header.stamp.sec, m.header.frame_id = k, f"robot_{robot}"
        return m
    if kind == "cmd_vel":
        m = Twist()
        m.linear.x, m.angular.z = k * 0.001, float(robot)
        return m
    raise ValueError(f"unknown stream kind {kind!r}")


def encode_record(topic: str, data: bytes) -> bytes:
    t = topic.encode()
    return len(t).to_bytes(4, "little") + t + len(data).to_bytes(4, "little") + data


def read_dump(path) -> list[tuple[str, bytes]]:
    """The (topic, bytes) a publisher sent, in order."""
    buf, out, i = open(path, "rb").read(), [], 0
    while i < len(buf):
        n = int.from_bytes(buf[i:i + 4], "little")
        topic = buf[i + 4:i + 4 + n].decode()
        i += 4 + n
        m = int.from_bytes(buf[i:i + 4], "little")
        out.append((topic, buf[i + 4:i + 4 + m]))
        i += 4 + m
    return out


TYPES = {"pose": RobotState, "odom": Odometry, "proximity": LaserScan, "cmd_vel": Twist}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--robots", type=int, default=2)
    ap.add_argument("--duration", type=float, default=2.0)
    ap.add_argument("--prefix", default="/robot_")
    ap.add_argument("--kinds", nargs="+", default=[k for k, _ in STREAMS])
    ap.add_argument("--rate-scale", type=float, default=1.0)
    ap.add_argument("--match-timeout", type=float, default=20.0)
    ap.add_argument("--dump", default=None, help="append every sent (topic, bytes) here")
    args = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node("bag_publisher")
    rates = dict(STREAMS, cmd_vel=10.0)
    streams = []  # (kind, robot, publisher, period)
    shared = {}
    for r in range(1, args.robots + 1):
        for kind in args.kinds:
            topic = topic_of(kind, r, args.prefix)
            if topic not in shared:
                shared[topic] = node.create_publisher(TYPES[kind], topic, QOS)
            streams.append((kind, r, shared[topic], 1.0 / (rates[kind] * args.rate_scale)))
    end = time.monotonic() + args.match_timeout
    while time.monotonic() < end and not all(p.get_subscription_count() > 0 for p in shared.values()):
        rclpy.spin_once(node, timeout_sec=0.05)
    if not all(p.get_subscription_count() > 0 for p in shared.values()):
        print("no subscriber matched", file=sys.stderr, flush=True)
        return 2
    time.sleep(0.3)  # let the last matched reader finish its handshake
    counts: dict[str, int] = {}
    dump = open(args.dump, "wb") if args.dump else None
    t0 = time.monotonic()
    next_k = [0] * len(streams)
    while True:
        now = time.monotonic() - t0
        if now >= args.duration:
            break
        soonest = args.duration
        for i, (kind, r, pub, period) in enumerate(streams):
            due = next_k[i] * period
            if due <= now:
                data = serialize_message(make(kind, r, next_k[i]))
                pub.publish(data)
                topic = topic_of(kind, r, args.prefix)
                if dump is not None:
                    dump.write(encode_record(topic, data))
                counts[topic] = counts.get(topic, 0) + 1
                next_k[i] += 1
                due = next_k[i] * period
            soonest = min(soonest, due)
        time.sleep(max(0.0, min(soonest - (time.monotonic() - t0), 0.01)))
    if dump is not None:
        dump.close()
    time.sleep(0.5)  # reliable: give the last samples time to be acknowledged
    print(json.dumps(counts, sort_keys=True), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
