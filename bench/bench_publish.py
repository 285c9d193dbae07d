"""Benchmark: what one RobotState publish costs the publishing process against the subscriber processes it
reaches (each its own DDS participant, over UDP on 127.0.0.1 as `swarm` runs), reliable and best effort, as a
message (rclpy converts it to C and serialises it) and as bytes serialised before.

A publisher process with 17 writers on /swarm/pose (a packed robot process) publishes 3,000 messages at about
1,000 a second to K subscriber processes; the figure is the publishing thread's CPU per publish (median of
--repeats). Prints and writes docs/_bench_publish.md.

    python -m bench.bench_publish [--subscribers 0,4,12] [--repeats 3]
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time

from bench.common import ROOT, commit, emit, load_average, machine, wait_for_idle

WRITERS = 17
COUNT = 3000
DOMAIN = 93


def _qos(reliable: bool):
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=50, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT)


def subscriber(reliable: bool) -> None:
    import rclpy
    from collabots_msgs.msg import RobotState
    rclpy.init()
    node = rclpy.create_node("bench_publish_sub")
    node.create_subscription(RobotState, "/swarm/pose", lambda _m: None, _qos(reliable), raw=True)
    try:
        rclpy.spin(node)
    except BaseException:  # SIGKILLed by the parent in the end; a SIGINT ends it here
        pass


def publisher(reliable: bool, subscribers: int) -> dict:
    import rclpy
    from rclpy.serialization import serialize_message
    from collabots_msgs.msg import RobotState
    rclpy.init()
    node = rclpy.create_node("bench_publish_pub")
    pubs = [node.create_publisher(RobotState, "/swarm/pose", _qos(reliable)) for _ in range(WRITERS)]
    end = time.monotonic() + 60.0
    while any(p.get_subscription_count() < subscribers for p in pubs) and time.monotonic() < end:
        time.sleep(0.2)
    time.sleep(2.0)  # the readers' side of the match too
    msg = RobotState()
    raw = serialize_message(msg)
    out = {"matched": min(p.get_subscription_count() for p in pubs)}
    for mode, payload in (("message", msg), ("bytes", raw)):
        spent = 0.0
        for k in range(COUNT):
            t = time.thread_time()
            pubs[k % WRITERS].publish(payload)
            spent += time.thread_time() - t
            if k % 10 == 9:
                time.sleep(0.01)
        out[mode] = spent / COUNT * 1e6
    return out


def measure(reliable: bool, subscribers: int) -> dict:
    from collabots_ros.processes import isolated_env
    env = isolated_env(DOMAIN)
    me = [sys.executable, "-m", "bench.bench_publish"]
    subs = [subprocess.Popen(me + ["--subscriber", str(int(reliable))], cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL) for _ in range(subscribers)]
    try:
        r = subprocess.run(me + ["--publisher", str(int(reliable)), str(subscribers)], cwd=ROOT, env=env,
                           capture_output=True, text=True, timeout=300)
    finally:
        for s in subs:  # rclpy shutdown can hang under load (shared/PLATFORM.md): no waiting on it
            s.kill()
        for s in subs:
            s.wait()
    if r.returncode != 0:
        sys.exit(f"bench_publish: the publisher failed: {r.stderr.strip().splitlines()[-1:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--subscribers", default="0,4,12", help="subscriber process counts [0,4,12]")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--write", default=str(ROOT / "docs" / "_bench_publish.md"))
    ap.add_argument("--subscriber", help=argparse.SUPPRESS)
    ap.add_argument("--publisher", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.subscriber is not None:
        subscriber(args.subscriber == "1")
        return
    if args.publisher is not None:
        print(json.dumps(publisher(args.publisher[0] == "1", int(args.publisher[1]))), flush=True)
        return
    try:
        counts = [int(x) for x in args.subscribers.split(",")]
    except ValueError:
        sys.exit(f"bench_publish: --subscribers wants counts like 0,4,12 (got {args.subscribers!r})")
    load0 = wait_for_idle()
    rows = []
    for reliable in (True, False):
        for k in counts:
            got = [measure(reliable, k) for _ in range(max(1, args.repeats))]
            row = {"reliable": reliable, "subs": k, "matched": min(g["matched"] for g in got),
                   "message": statistics.median(g["message"] for g in got),
                   "bytes": statistics.median(g["bytes"] for g in got)}
            rows.append(row)
            print(row, flush=True)
    base = {r["reliable"]: r for r in rows if r["subs"] == counts[0]}
    lines = ["### One publish against the processes it reaches (bench/bench_publish.py)", "",
             f"Machine: {machine()}. Code at commit {commit()}. {WRITERS} writers on /swarm/pose in one process, {COUNT} "
             f"RobotStates at about 1,000 a second, UDP on 127.0.0.1; the publishing thread's CPU per publish, median "
             f"of {args.repeats}. Load average {load0:.1f} at the start, {load_average():.1f} at the end.", "",
             "| QoS | subscriber processes (matched) | µs per publish, message | µs per publish, bytes | "
             f"µs per more process (message) |", "|---|---|---|---|---|"]
    for r in rows:
        b = base[r["reliable"]]
        per = (r["message"] - b["message"]) / (r["subs"] - b["subs"]) if r["subs"] != b["subs"] else float("nan")
        lines.append(f"| {'reliable' if r['reliable'] else 'best effort'} | {r['subs']} ({r['matched']}) | "
                     f"{r['message']:.0f} | {r['bytes']:.0f} | {per:.0f} |")
    emit(lines, args.write)


if __name__ == "__main__":
    main()
